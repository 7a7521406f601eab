#!/usr/bin/python3
"""halfwayd's HTTP transport under pressure and against odd requests, over raw sockets.

usage: check_transport.py HALFWAYD

Connections: with --max-connections=3, three idle keep-alive connections are served and a
fourth gets 503 queue_full and is closed; once one closes a new one is served; the
halfway_connections gauge counts them. Descriptors: under a low RLIMIT_NOFILE, connections past
it neither flood the log nor spin a core (accepting pauses), and the daemon serves again once
they close. Memory: 16 simultaneous 32 MiB uploads against --max-inflight-body-bytes=64 MiB get
503 with Retry-After past the budget (a chunked upload too, when a chunk crosses it), RSS stays
within the budget plus slack, /healthz answers throughout, and the budget is given back.
Strictness: no Host (HTTP/1.1) and two Hosts are 400, HTTP/1.0 without Host is served;
obsolete line folding is 400; a malformed chunked body is 400 with a log line; a 64 MB chunk
extension is 400 long before it is sent, a 2 KiB one 400, a short one served; trailers count
against --max-header-bytes; a request whose headers already decide its answer (404, 405, 415, a
body on a GET route) gets it at once, with no 100 Continue and without its body read; --static
serves no dotfile or dot-folder. Standard library only; helpers from daemon_support.py.
"""

import os
import re
import resource
import select
import socket
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon_support  # noqa: E402
from daemon_support import Daemon, check, problem, raw_exchange  # noqa: E402

MIB = 1 << 20
DEFAULT_SCENE_PATH = daemon_support.DEFAULT_SCENE_PATH


def read_response(sock, timeout=30):
    """Reads one response (headers, then a Content-Length body) from a blocking socket.

    Returns (status, lower-cased headers, body), or (None, {}, b"") when the connection ends
    before a status line.
    """
    sock.settimeout(timeout)
    data = b""
    try:
        while b"\r\n\r\n" not in data:
            chunk = sock.recv(65536)
            if not chunk:
                break
            data += chunk
        head, _, body = data.partition(b"\r\n\r\n")
        lines = head.decode("latin-1").split("\r\n")
        match = re.match(r"HTTP/1\.[01] (\d{3}) ", lines[0] + " ")
        if not match:
            return None, {}, b""
        headers = {}
        for line in lines[1:]:
            name, _, value = line.partition(":")
            headers[name.strip().lower()] = value.strip()
        length = int(headers.get("content-length", "0"))
        while len(body) < length:
            chunk = sock.recv(65536)
            if not chunk:
                break
            body += chunk
        return int(match.group(1)), headers, body
    except (socket.timeout, ConnectionResetError):
        return None, {}, b""


def closed_by_peer(sock, timeout=5):
    """Whether the daemon closes the connection (EOF or reset) within `timeout`."""
    sock.settimeout(timeout)
    try:
        while True:
            if not sock.recv(65536):
                return True
    except ConnectionResetError:
        return True
    except socket.timeout:
        return False


def connect(daemon, timeout=30):
    return socket.create_connection((daemon.host, daemon.port), timeout=timeout)


def exchange_on(sock, request):
    sock.sendall(request)
    return read_response(sock)


def get(path, extra=b""):
    return b"GET " + path.encode() + b" HTTP/1.1\r\nHost: x\r\n" + extra + b"\r\n"


def stream_upload(daemon, head, total, filler=b" ", tail=b"", timeout=60):
    """Sends `head`, then `total` bytes of `filler`, then `tail`, while watching for an answer.

    An answer that comes early (a refusal before the body is read) stops the sending. Returns
    (status, headers, body, bytes of filler sent before the answer, seconds to the answer).
    """
    started = time.monotonic()
    sock = connect(daemon, timeout)
    try:
        sock.sendall(head)
        block = memoryview(filler * max(1, 256 * 1024 // len(filler)))
        pending = memoryview(b"")
        sent = 0
        tail_sent = False
        sock.setblocking(False)
        while time.monotonic() - started < timeout:
            want_write = sent < total or not tail_sent
            readable, writable, _ = select.select([sock], [sock] if want_write else [], [], 1.0)
            if readable:
                break
            if not writable:
                continue
            if not pending:
                if sent < total:
                    pending = block[:min(len(block), total - sent)]
                elif not tail_sent:
                    pending = memoryview(tail)
                    tail_sent = True
                    if not pending:
                        continue
            try:
                n = sock.send(pending)
            except BlockingIOError:
                continue
            except (BrokenPipeError, ConnectionResetError):
                break
            if sent < total:
                sent += n
            pending = pending[n:]
        sock.setblocking(True)
        status, headers, body = read_response(sock, timeout)
        return status, headers, body, sent, time.monotonic() - started
    finally:
        sock.close()


def gauge(text, name):
    match = re.search(r"^" + name + r" (\d+)$", text, re.M)
    return int(match.group(1)) if match else None


def cpu_seconds(pid):
    """utime + stime of a process, in seconds (/proc/PID/stat fields 14 and 15)."""
    with open(f"/proc/{pid}/stat") as file:
        fields = file.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def status_kib(pid, field):
    with open(f"/proc/{pid}/status") as file:
        for line in file:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    return 0


def check_connection_limit(binary):
    daemon = Daemon(binary, "--workers=1", "--max-connections=3")
    try:
        held = [connect(daemon) for _ in range(2)]
        for i, sock in enumerate(held):
            status, _, _ = exchange_on(sock, get("/healthz"))
            check(status == 200, f"max-connections: connection {i + 1} served", status)
        scraper = connect(daemon)
        held.append(scraper)
        status, _, body = exchange_on(scraper, get("/metrics"))
        check(status == 200 and gauge(body.decode(), "halfway_connections") == 3,
              "halfway_connections is 3 with three connections open",
              gauge(body.decode(), "halfway_connections"))

        with connect(daemon) as fourth:
            status, headers, body = exchange_on(fourth, get("/healthz"))
            problem(status, headers, body, 503, "queue_full", "the 4th connection past 3")
            check(headers.get("retry-after") == "1", "the 4th connection: Retry-After: 1")
            check(closed_by_peer(fourth), "the 4th connection is closed after its 503")
        # The three held ones are still served (keep-alive), the refused one took no slot.
        status, _, _ = exchange_on(held[1], get("/healthz"))
        check(status == 200, "a held connection is still served after the refusal", status)

        held.pop(0).close()
        served = None
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            sock = connect(daemon)
            status, _, _ = exchange_on(sock, get("/healthz"))
            if status == 200:
                served = sock
                break
            sock.close()
            time.sleep(0.05)
        check(served is not None, "after one of three closes, a new connection is served")
        if served is not None:
            held.append(served)
            status, _, body = exchange_on(served, get("/metrics"))
            check(gauge(body.decode(), "halfway_connections") == 3,
                  "halfway_connections is 3 again", gauge(body.decode(), "halfway_connections"))
        for sock in held:
            sock.close()
        # Every slot comes back when its connection ends.
        check(daemon_support.wait_until(
            lambda: gauge(daemon.request("GET", "/metrics")[2].decode(),
                          "halfway_connections") == 1, timeout=5),
              "halfway_connections falls back to 1 (the scrape's own) once they close")
    finally:
        check(daemon.stop() == 0, "max-connections daemon exits 0")


def check_descriptor_exhaustion(binary):
    fd_limit = 64
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    # The daemon inherits the lowered soft limit; this process gets its own back at once.
    resource.setrlimit(resource.RLIMIT_NOFILE, (fd_limit, hard))
    try:
        daemon = Daemon(binary, "--workers=1")
    finally:
        resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))
    pid = daemon.process.pid
    held = []
    try:
        in_use = len(os.listdir(f"/proc/{pid}/fd"))
        # Enough to use up every descriptor and leave 40 connections waiting in the backlog.
        for _ in range(fd_limit - in_use + 40):
            held.append(socket.create_connection((daemon.host, daemon.port), timeout=10))
        check(daemon_support.wait_until(lambda: len(os.listdir(f"/proc/{pid}/fd")) >= fd_limit - 1,
                                      timeout=10),
              "the daemon's descriptors are used up", len(os.listdir(f"/proc/{pid}/fd")))
        time.sleep(0.3)

        def accept_lines():
            # After the text format's timestamp.
            return len(re.findall(r"^\S+Z halfwayd: accept: ", daemon.stderr(), re.M))

        lines_before, cpu_before, started = accept_lines(), cpu_seconds(pid), time.monotonic()
        time.sleep(3.0)
        elapsed = time.monotonic() - started
        lines = accept_lines() - lines_before
        cpu = cpu_seconds(pid) - cpu_before
        print(f"descriptors used up: {lines} accept log lines and {cpu:.2f} s CPU in "
              f"{elapsed:.1f} s", flush=True)
        check(0 < accept_lines() and lines <= 2 * elapsed + 1,
              "out of descriptors: at most about one accept log line a second", lines)
        check(cpu <= 0.15 * elapsed, "out of descriptors: the daemon does not spin",
              f"{cpu:.2f} s CPU in {elapsed:.1f} s")
        check(re.search(r"accept: Too many open files.*accepting paused for \d+ ms",
                        daemon.stderr()) is not None, "the accept line says accepting paused")
        for sock in held:
            sock.close()
        held = []
        served = daemon_support.wait_until(
            lambda: daemon.request("GET", "/healthz", timeout=5)[0] == 200, timeout=15,
            interval=0.2)
        check(served, "once the connections close the daemon serves again")
    except OSError as error:
        check(False, "descriptor exhaustion check ran", repr(error))
    finally:
        for sock in held:
            sock.close()
        check(daemon.stop() == 0, "the fd-limited daemon exits 0")


def check_body_budget(binary):
    budget = 64 * MIB
    upload = 32 * MIB
    daemon = Daemon(binary, "--workers=1", f"--max-inflight-body-bytes={budget}",
                    f"--max-body-bytes={128 * MIB}")
    pid = daemon.process.pid
    try:
        head = (b"POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                b"Content-Length: " + str(upload).encode() + b"\r\n\r\n")
        baseline_rss = status_kib(pid, "VmRSS")
        peak_rss = [baseline_rss]
        done = threading.Event()

        def sample():
            while not done.is_set():
                peak_rss[0] = max(peak_rss[0], status_kib(pid, "VmRSS"))
                time.sleep(0.005)

        health = []

        def probe_health():
            while not done.is_set():
                started = time.monotonic()
                try:
                    status = daemon.request("GET", "/healthz", timeout=10)[0]
                except OSError:
                    status = None
                health.append((status, time.monotonic() - started))
                time.sleep(0.05)

        results = [None] * 16
        barrier = threading.Barrier(16)

        def client(i):
            barrier.wait()
            results[i] = stream_upload(daemon, head, upload, filler=b"x")

        threads = [threading.Thread(target=sample), threading.Thread(target=probe_health)]
        clients = [threading.Thread(target=client, args=(i,)) for i in range(16)]
        for thread in threads + clients:
            thread.start()
        for thread in clients:
            thread.join(180)
        done.set()
        for thread in threads:
            thread.join(30)
        hwm = status_kib(pid, "VmHWM")

        statuses = [r[0] if r else None for r in results]
        refused = [r for r in results if r and r[0] == 503]
        # Admitted bodies are read whole, then refused by the parser at their first byte
        # (invalid_json): the memory is the transport's alone. (A body of spaces would not do:
        # the JSON parser keeps the white space it skips, several times over.)
        admitted = [r for r in results if r and r[0] == 400]
        print(f"16 x 32 MiB uploads, budget 64 MiB: statuses {sorted(map(str, statuses))}; "
              f"RSS {baseline_rss // 1024} MiB before, peak sampled {peak_rss[0] // 1024} MiB, "
              f"VmHWM {hwm // 1024} MiB; /healthz {len(health)} probes, slowest "
              f"{max((h[1] for h in health), default=0):.3f} s", flush=True)
        check(len(refused) + len(admitted) == 16, "every upload is answered 400 or 503", statuses)
        check(len(refused) >= 1, "some uploads past the body budget get 503", statuses)
        check(len(admitted) >= 1, "uploads within the budget are read", statuses)
        for status, headers, body, sent, _ in refused[:3]:
            problem(status, headers, body, 503, "queue_full", "upload past the body budget")
            check(headers.get("retry-after") == "1", "budget 503: Retry-After: 1")
            check(sent < upload, "budget 503 comes before the body is sent", sent)
        for status, headers, body, _, _ in admitted[:2]:
            problem(status, headers, body, 400, "invalid_json", "upload within the budget")
        # Budget + the baseline + slack: a body's copy while it is parsed, the read buffers.
        bound_kib = (budget + 48 * MIB) // 1024
        check(peak_rss[0] - baseline_rss <= bound_kib,
              "RSS grows by at most the body budget + 48 MiB",
              f"{(peak_rss[0] - baseline_rss) // 1024} MiB")
        check(hwm - baseline_rss <= bound_kib, "VmHWM stays within the budget + 48 MiB",
              f"{(hwm - baseline_rss) // 1024} MiB")
        check(len(health) >= 3 and all(h[0] == 200 for h in health),
              "/healthz answers 200 throughout the uploads", [h[0] for h in health][:20])
        check(max((h[1] for h in health), default=99) < 2.0,
              "/healthz stays quick during the uploads")

        # The budget was given back: one upload alone is read again.
        status, headers, body, _, _ = stream_upload(daemon, head, upload, filler=b"x")
        problem(status, headers, body, 400, "invalid_json", "an upload after the others ended")

        # A chunked body takes the budget chunk by chunk: the chunk that crosses it is 503.
        chunk = 16 * MIB
        chunked_head = (b"POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                        b"Transfer-Encoding: chunked\r\n\r\n")
        piece = f"{chunk:x}\r\n".encode() + b"x" * chunk + b"\r\n"
        status, headers, body, sent, _ = stream_upload(daemon, chunked_head, 5 * len(piece),
                                                       filler=piece, tail=b"0\r\n\r\n")
        problem(status, headers, body, 503, "queue_full", "a chunked body crossing the budget")
        check(sent < 5 * len(piece), "the crossing chunk is refused before it is read", sent)
        status, headers, body, _, _ = stream_upload(daemon, chunked_head, 3 * len(piece),
                                                    filler=piece, tail=b"0\r\n\r\n")
        problem(status, headers, body, 400, "invalid_json", "a chunked body within the budget")
    finally:
        check(daemon.stop() == 0, "body-budget daemon exits 0")


def check_strictness(binary, scratch):
    with open(DEFAULT_SCENE_PATH) as file:
        scene = file.read().encode()
    static = os.path.join(scratch, "static")
    os.makedirs(os.path.join(static, ".git"))
    os.makedirs(os.path.join(static, "a", ".hidden"))
    for name, text in {"index.html": "<p>front</p>", ".env": "SECRET=1",
                       ".git/config": "[core] SECRET", "a/.hidden/b.txt": "SECRET hidden",
                       "a/.profile": "SECRET profile", "a/plain.txt": "plain"}.items():
        with open(os.path.join(static, name), "w") as file:
            file.write(text)
    daemon = Daemon(binary, "--workers=1", f"--static={static}")
    try:
        # Host (RFC 9112 section 3.2).
        answer = raw_exchange(daemon, b"GET /healthz HTTP/1.1\r\n\r\n")
        check(answer.startswith(b"HTTP/1.1 400 ") and b'"code":"invalid_value"' in answer
              and b"Host" in answer, "HTTP/1.1 without Host -> 400", answer[:60])
        answer = raw_exchange(daemon, b"GET /healthz HTTP/1.1\r\nHost: a\r\nHost: b\r\n\r\n")
        check(answer.startswith(b"HTTP/1.1 400 "), "two Host headers -> 400", answer[:60])
        answer = raw_exchange(daemon, b"GET /healthz HTTP/1.0\r\n\r\n")
        check(answer.startswith(b"HTTP/1.0 200 "), "HTTP/1.0 without Host is served", answer[:60])

        # Obsolete line folding (RFC 9112 section 5.2), with and without a value before it.
        for what, folded in (("a folded value", b"X-A: one\r\n two\r\n"),
                             ("a value folded onto an empty line", b"X-A:\r\n\ttwo\r\n"),
                             ("white space before the first field", b" X-A: one\r\n")):
            answer = raw_exchange(daemon, b"GET /healthz HTTP/1.1\r\n" + folded +
                                  b"Host: x\r\n\r\n")
            check(answer.startswith(b"HTTP/1.1 400 ") and b"folding" in answer,
                  f"obs-fold: {what} -> 400", answer[:60])
        check(raw_exchange(daemon, get("/healthz", b"X-A: one two\r\n"),
                           read_until_close=False).startswith(b"HTTP/1.1 200 "),
              "a value with inner spaces is no fold")

        # Malformed chunked bodies: 400 and a log line, not a silent close.
        chunked = (b"POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                   b"X-Request-Id: bad-chunk-{}\r\nTransfer-Encoding: chunked\r\n\r\n")
        for i, body in enumerate((b"zz\r\n{}\r\n0\r\n\r\n", b"2\r\n{}XX0\r\n\r\n",
                                  b"2;=\r\n{}\r\n0\r\n\r\n")):
            answer = raw_exchange(daemon, chunked.replace(b"{}", str(i).encode()) + body)
            check(answer.startswith(b"HTTP/1.1 400 ") and b'"code":"invalid_value"' in answer,
                  f"malformed chunked body {body[:8]!r} -> 400", answer[:60])
            check(re.search(rf"^\S+Z POST /v1/render - .* id=bad-chunk-{i} .+$", daemon.stderr(),
                            re.M) is not None, f"malformed chunked body {i}: the reason is logged")

        # Chunk extensions: a short one is fine, 2 KiB is 400, and 64 MB is 400 long before it
        # has been sent.
        body = f"{len(scene):x};name=value\r\n".encode() + scene + b"\r\n0\r\n\r\n"
        answer = raw_exchange(daemon, chunked.replace(b"{}", b"ext") + body,
                              read_until_close=False)
        check(answer.startswith(b"HTTP/1.1 200 "), "a short chunk extension is served",
              answer[:60])
        body = f"{len(scene):x};x=".encode() + b"a" * 2048 + b"\r\n" + scene + b"\r\n0\r\n\r\n"
        answer = raw_exchange(daemon, chunked.replace(b"{}", b"ext2k") + body)
        check(answer.startswith(b"HTTP/1.1 400 ") and b"chunk extension" in answer,
              "a 2 KiB chunk extension -> 400", answer[:60])
        status, headers, body, sent, seconds = stream_upload(
            daemon, chunked.replace(b"{}", b"ext64m") + b"10;x=", 64 * 1000 * 1000, filler=b"a")
        problem(status, headers, body, 400, "invalid_value", "a 64 MB chunk extension")
        check(sent < 16 * MIB and seconds < 5,
              "a 64 MB chunk extension is refused long before it is sent",
              f"{sent} bytes sent, {seconds:.2f} s")

        # Trailers count against --max-header-bytes (16384).
        body = f"{len(scene):x}\r\n".encode() + scene + b"\r\n0\r\nX-Trailer: 1\r\n\r\n"
        answer = raw_exchange(daemon, chunked.replace(b"{}", b"trailer") + body,
                              read_until_close=False)
        check(answer.startswith(b"HTTP/1.1 200 "), "a small trailer is accepted", answer[:60])
        body = (f"{len(scene):x}\r\n".encode() + scene + b"\r\n0\r\nX-Trailer: " + b"t" * 20000 +
                b"\r\n\r\n")
        answer = raw_exchange(daemon, chunked.replace(b"{}", b"big-trailer") + body)
        check(answer.startswith(b"HTTP/1.1 431 "), "a 20 KB trailer -> 431", answer[:60])

        # Screening: the headers decide, no 100 Continue, the body is not read.
        expect = b"Expect: 100-continue\r\nContent-Length: 100000\r\n"
        for what, request, status_code, code in (
                ("a text/plain scene", b"POST /v1/render HTTP/1.1\r\nHost: x\r\n"
                 b"Content-Type: text/plain\r\n" + expect, 415, "unsupported_media_type"),
                ("no such path", b"POST /v1/nothing HTTP/1.1\r\nHost: x\r\n"
                 b"Content-Type: application/json\r\n" + expect, 404, "not_found"),
                ("a body on GET /v1/render", b"GET /v1/render HTTP/1.1\r\nHost: x\r\n" + expect,
                 405, "method_not_allowed"),
                ("a body on GET /healthz", b"GET /healthz HTTP/1.1\r\nHost: x\r\n" + expect,
                 400, "invalid_value")):
            with connect(daemon) as sock:
                sock.sendall(request + b"\r\n")
                answer = read_response(sock)
                problem(*answer, status_code, code, f"screened: {what}")
                check(closed_by_peer(sock), f"screened: {what}: the connection closes")
        with connect(daemon) as sock:
            sock.sendall(b"POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json"
                         b"\r\nExpect: 100-continue\r\nContent-Length: " +
                         str(len(scene)).encode() + b"\r\n\r\n")
            sock.settimeout(10)
            check(sock.recv(4096).startswith(b"HTTP/1.1 100 Continue\r\n"),
                  "a JSON POST /v1/render still gets 100 Continue")

        # Dotfiles and dot-folders of --static are 404, the plain files next to them served.
        for path in ("/.env", "/.git/config", "/a/.hidden/b.txt", "/a/.profile", "/%2eenv"):
            status, headers, body = daemon.request("GET", path)
            problem(status, headers, body, 404, "not_found", f"--static {path}")
            check(b"SECRET" not in body, f"{path}: nothing of the file in the answer")
        check(daemon.request("GET", "/a/plain.txt")[2] == b"plain", "--static /a/plain.txt 200")
        check(daemon.request("GET", "/")[0] == 200, "--static / 200")
    finally:
        check(daemon.stop() == 0, "strictness daemon exits 0")


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    binary = sys.argv[1]
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as scratch:
        check_strictness(binary, scratch)
    check_connection_limit(binary)
    check_descriptor_exhaustion(binary)
    check_body_budget(binary)
    print(f"transport: {daemon_support.passed} passed, {daemon_support.failed} failed "
          f"({time.monotonic() - started:.1f} s)")
    return 1 if daemon_support.failed else 0


if __name__ == "__main__":
    sys.exit(main())
