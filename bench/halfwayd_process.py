"""Starting halfwayd for a benchmark: one place for the command line and its listening line."""

import re
import subprocess


def start(binary, *args, env=None, log=None):
    """halfwayd on an ephemeral port with `args`; returns (process, port) once it listens.
    Its log (stderr: one line per request, with the request id) goes to the file `log` when one
    is named, or nowhere."""
    log_file = open(log, "wb") if log else subprocess.DEVNULL
    try:
        process = subprocess.Popen([binary, "--port", "0", *args], env=env,
                                   stdout=subprocess.PIPE, stderr=log_file)
    finally:
        if log:
            log_file.close()
    line = process.stdout.readline().decode()
    match = re.fullmatch(r"listening on http://[\d.]+:(\d+)\n", line)
    if not match:
        process.kill()
        raise RuntimeError(f"halfwayd did not start: {line!r}")
    return process, int(match.group(1))
