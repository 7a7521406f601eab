"""What check_scale_out.py and check_container.py share: halfwayd replicas on fixed loopback
ports (a replica restarted after SIGKILL must come back where nginx expects it), nginx running
docker/nginx.conf itself, and its access log read back.

docker/nginx.conf names the compose services (`server replica-N:8080`) and listens on 8080.
`render_nginx_conf` replaces exactly those addresses, and nothing else, with loopback ones:
every directive and parameter the tests exercise is the committed file's.
"""

import fcntl
import os
import re
import signal
import socket
import subprocess
import tempfile
import threading
import time

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
NGINX_CONF = os.path.join(ROOT, "docker", "nginx.conf")
UPSTREAM_SERVER = re.compile(r"^(\s*server\s+)replica-(\d+):8080(\s)", re.MULTILINE)
LISTEN = re.compile(r"^(\s*listen\s+)8080;", re.MULTILINE)


def free_port():
    """A loopback port nothing listens on now (the kernel's pick for port 0)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def render_nginx_conf(replica_ports, listen_port, text=None):
    """docker/nginx.conf with its replica addresses and listen port put on loopback."""
    if text is None:
        with open(NGINX_CONF) as file:
            text = file.read()
    servers = UPSTREAM_SERVER.findall(text)
    if [int(number) for _, number, _ in servers] != list(range(1, len(replica_ports) + 1)):
        raise RuntimeError(f"docker/nginx.conf: expected upstream servers replica-1.."
                           f"replica-{len(replica_ports)}:8080, found {servers}")
    if len(LISTEN.findall(text)) != 1:
        raise RuntimeError("docker/nginx.conf: expected exactly one 'listen 8080;'")
    text = UPSTREAM_SERVER.sub(
        lambda m: f"{m.group(1)}127.0.0.1:{replica_ports[int(m.group(2)) - 1]}{m.group(3)}", text)
    return LISTEN.sub(lambda m: f"{m.group(1)}127.0.0.1:{listen_port};", text)


def nginx_command(conf_path, scratch, test_only=False):
    """nginx on a rendered config: its prefix, pid file and early error log in `scratch`, in
    the foreground (the config itself sets neither `pid` nor `daemon`, as in the image)."""
    command = ["nginx", "-p", scratch, "-c", conf_path, "-e", os.path.join(scratch, "error.log"),
               "-g", f"pid {os.path.join(scratch, 'nginx.pid')}; daemon off;"]
    if test_only:
        command.append("-t")
    return command


class Nginx:
    """nginx running docker/nginx.conf (rendered for loopback) in a scratch folder."""

    def __init__(self, replica_ports, scratch, text=None, name="nginx"):
        self.port = free_port()
        self.folder = os.path.join(scratch, name)
        os.makedirs(self.folder, exist_ok=True)
        self.conf = os.path.join(self.folder, "nginx.conf")
        with open(self.conf, "w") as file:
            file.write(render_nginx_conf(replica_ports, self.port, text))
        self.access_log = os.path.join(self.folder, "stdout.log")
        self.stderr_log = os.path.join(self.folder, "stderr.log")
        self.process = subprocess.Popen(
            nginx_command(self.conf, self.folder), stdout=open(self.access_log, "wb"),
            stderr=open(self.stderr_log, "wb"), stdin=subprocess.DEVNULL)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError("nginx exited at start:\n" + self.errors())
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=1).close()
                return
            except OSError:
                time.sleep(0.05)
        self.stop()
        raise RuntimeError("nginx did not listen within 20 s:\n" + self.errors())

    def errors(self):
        text = ""
        for path in (self.stderr_log, os.path.join(self.folder, "error.log")):
            if os.path.exists(path):
                with open(path, errors="replace") as file:
                    text += file.read()
        return text

    def log_entries(self):
        """The access log (docker/nginx.conf's `halfway` format), one dict per request."""
        entries = []
        with open(self.access_log, errors="replace") as file:
            for line in file:
                match = ACCESS_LINE.match(line.rstrip("\n"))
                if match:
                    entries.append(match.groupdict())
        return entries

    def stop(self):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGQUIT)  # graceful: finish requests, then exit
            try:
                self.process.wait(10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


ACCESS_LINE = re.compile(
    r't=(?P<time>[\d.]+) (?P<client>\S+) "(?P<request>[^"]*)" (?P<status>\d+) (?P<bytes>\d+) rt=(?P<rt>\S+) '
    r'id=(?P<id>\S+) upstream=(?P<upstream>.*?) upstream_status=(?P<upstream_status>.*?) '
    r'upstream_ms=(?P<upstream_ms>.*)$')


class Replica:
    """One halfwayd on a fixed loopback port; start() again after kill() brings it back on the
    same port, as a supervisor would."""

    def __init__(self, binary, name, args=(), env_extra=None, port=None):
        self.binary = binary
        self.name = name
        self.args = list(args)
        self.env_extra = dict(env_extra or {})
        self.port = port or free_port()
        self.process = None
        # Appended to by every start of the replica, read back while one runs.
        self.log = tempfile.TemporaryFile()
        fcntl.fcntl(self.log.fileno(), fcntl.F_SETFL,
                    fcntl.fcntl(self.log.fileno(), fcntl.F_GETFL) | os.O_APPEND)

    @property
    def address(self):
        return f"127.0.0.1:{self.port}"

    def start(self, timeout=60):
        env = dict(os.environ)
        env.update(self.env_extra)
        self.process = subprocess.Popen(
            [self.binary, "--port", str(self.port), *self.args], stdout=subprocess.PIPE,
            stderr=self.log, stdin=subprocess.DEVNULL, env=env)
        line = [b""]
        reader = threading.Thread(target=lambda: line.__setitem__(0, self.process.stdout.readline()),
                                  daemon=True)
        reader.start()
        reader.join(timeout)
        if not line[0].decode().startswith("listening on http://"):
            self.kill()
            raise RuntimeError(f"{self.name} did not announce itself: {line[0]!r}\n"
                               + self.stderr()[-2000:])
        return self

    def kill(self):
        if self.process and self.process.poll() is None:
            self.process.kill()
            self.process.wait()

    def stop(self, timeout=60):
        if self.process and self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.kill()

    def stderr(self):
        self.log.seek(0)
        return self.log.read().decode(errors="replace")
