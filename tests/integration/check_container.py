#!/usr/bin/python3
"""What docker/ would do, checked on the host (no Docker engine runs where the tests run).

usage: check_container.py HALFWAYD [HALFWAY]

- docker/compose.yaml parses (python3-yaml) and names what it must: three replicas built from
  docker/Dockerfile's runtime stage with the image's environment, a unique HALFWAY_INSTANCE and
  the shared job store, each with the image's /readyz health check and a stop grace longer than
  the drain; nginx built from the nginx stage publishing 8080; Redis with its append-only file;
  Prometheus scraping every replica's /metrics; nginx's upstream naming the same replicas.
- docker/Dockerfile: Debian 12 stages, the package lists installed from the files run.sh reads,
  a non-root USER, HALFWAY_BIND=0.0.0.0, EXPOSE of HALFWAY_PORT, a HEALTHCHECK through
  `halfwayd --probe` on /readyz, STOPSIGNAL SIGTERM.
- docker/nginx.conf: `nginx -t` passes, and its numbers agree with the daemon's defaults as
  `halfwayd --help` prints them (body size, deadline, body and idle timeouts); an nginx with no
  replica answers the contract's 503 problem document with Retry-After.
- docker/packages-runtime.txt covers every library halfwayd links (ldd) and every one it loads
  at run time (the EGL vendor and DRI driver it dlopens, read from /proc/PID/maps after a
  render): each file's package (dpkg -S) is in the list or a dependency of one; and every
  package in the list owns a library halfwayd needs directly or loads, or one the image's
  `halfway` tool (HALFWAY, when given) links: libassimp5 is the tool's alone (`halfway import`).
- The daemon as the image runs it: an unprivileged user, only the image's environment, from
  /; it listens on 0.0.0.0, renders, the HEALTHCHECK command exactly as the Dockerfile writes it
  exits 0, and SIGTERM (the STOPSIGNAL) ends it with status 0.
- `halfwayd --probe`: 0 on /readyz and /healthz of a live daemon, 1 for a 404, a 503, a closed
  port and a server that never answers (within its timeout), 2 for a bad URL.
"""

import http.client
import json
import os
import re
import shlex
import socket
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon_support  # noqa: E402 - the one check() and its counts
from daemon_support import check  # noqa: E402
import yaml  # noqa: E402 - python3-yaml, docker/packages-test.txt
from scale_out_support import (NGINX_CONF, ROOT, Nginx, Replica, free_port,  # noqa: E402
                               nginx_command, render_nginx_conf)

DOCKER = os.path.join(ROOT, "docker")
REPLICAS = ["replica-1", "replica-2", "replica-3"]

def read(path):
    with open(path) as file:
        return file.read()


def package_list(name):
    text = re.sub(r"#.*", "", read(os.path.join(DOCKER, name)))
    return text.split()


# --- the Dockerfile ------------------------------------------------------------------------

def dockerfile_stages():
    """{stage name: {"from": image, "instructions": [(KEYWORD, arguments)]}}, ARGs resolved."""
    text = read(os.path.join(DOCKER, "Dockerfile"))
    lines = [line for line in text.splitlines() if not line.lstrip().startswith("#")]
    joined = re.sub(r"\\\n", " ", "\n".join(lines))
    args, stages, current = {}, {}, None
    for line in joined.splitlines():
        if not line.strip():
            continue
        keyword, _, rest = line.strip().partition(" ")
        keyword, rest = keyword.upper(), re.sub(r"\s+", " ", rest.strip())
        if keyword == "ARG" and current is None:
            name, _, value = rest.partition("=")
            args[name] = value
            continue
        rest = re.sub(r"\$\{(\w+)\}", lambda m: args.get(m.group(1), m.group(0)), rest) \
            if keyword == "FROM" else rest
        if keyword == "FROM":
            parts = rest.split()
            name = parts[2] if len(parts) == 3 and parts[1].upper() == "AS" else f"#{len(stages)}"
            current = {"from": parts[0], "instructions": []}
            stages[name] = current
            continue
        current["instructions"].append((keyword, rest))
    return stages


def instruction(stage, keyword):
    return [rest for key, rest in stage["instructions"] if key == keyword]


def image_environment(stage):
    """ENV K=V ... of a stage, in order."""
    environment = {}
    for rest in instruction(stage, "ENV"):
        for item in shlex.split(rest):
            key, _, value = item.partition("=")
            environment[key] = value
    return environment


def check_dockerfile():
    stages = dockerfile_stages()
    for name in ("build", "runtime", "gpu", "nginx"):
        check(name in stages, f"Dockerfile: a '{name}' stage", list(stages))
    for name, stage in stages.items():
        image = stage["from"]
        check(image.startswith("debian:12") or image in stages,
              f"Dockerfile: stage {name} is Debian 12 or built on one", image)
    build, runtime = stages.get("build"), stages.get("runtime")
    if not (build and runtime):
        return stages
    check(any("packages-build.txt" in rest for rest in instruction(build, "COPY")) and
          any("packages-build.txt" in rest and "apt-get install" in rest
              for rest in instruction(build, "RUN")),
          "Dockerfile: the build stage installs docker/packages-build.txt")
    check(any("packages-runtime.txt" in rest and "apt-get install" in rest and
              "--no-install-recommends" in rest for rest in instruction(runtime, "RUN")),
          "Dockerfile: the runtime stage installs docker/packages-runtime.txt, no recommends")
    check(not any(word.endswith("-dev") for word in package_list("packages-runtime.txt")),
          "packages-runtime.txt: no -dev package")
    check(any("--from=build" in rest for rest in instruction(runtime, "COPY")),
          "Dockerfile: the runtime stage takes the binaries from the build stage")
    users = instruction(runtime, "USER")
    check(len(users) == 1 and users[0] not in ("root", "0"), "Dockerfile: a non-root USER", users)
    environment = image_environment(runtime)
    check(environment.get("HALFWAY_BIND") == "0.0.0.0", "Dockerfile: HALFWAY_BIND=0.0.0.0",
          environment)
    port = environment.get("HALFWAY_PORT")
    check(instruction(runtime, "EXPOSE") == [port], "Dockerfile: EXPOSE is HALFWAY_PORT",
          (instruction(runtime, "EXPOSE"), port))
    check(instruction(runtime, "STOPSIGNAL") == ["SIGTERM"], "Dockerfile: STOPSIGNAL SIGTERM")
    healthchecks = instruction(runtime, "HEALTHCHECK")
    check(len(healthchecks) == 1 and
          re.search(r"CMD halfwayd --probe \"http://127\.0\.0\.1:\$\{HALFWAY_PORT\}/readyz\"",
                    healthchecks[0]) is not None,
          "Dockerfile: HEALTHCHECK runs halfwayd --probe on /readyz at HALFWAY_PORT", healthchecks)
    check(instruction(runtime, "ENTRYPOINT") == ['["halfwayd"]'], "Dockerfile: ENTRYPOINT halfwayd")
    gpu = image_environment(stages.get("gpu", {"instructions": []}))
    check(gpu.get("NVIDIA_DRIVER_CAPABILITIES") == "graphics,compute,utility",
          "Dockerfile: the gpu stage asks the NVIDIA toolkit for the graphics capability", gpu)
    check(any("docker/nginx.conf /etc/nginx/nginx.conf" in rest
              for rest in instruction(stages.get("nginx", {"instructions": []}), "COPY")),
          "Dockerfile: the nginx stage runs docker/nginx.conf")
    return stages


def healthcheck_command(stages):
    """The runtime stage's HEALTHCHECK command, shell form, as the image's /bin/sh runs it."""
    rest = instruction(stages["runtime"], "HEALTHCHECK")[0]
    return rest[rest.index("CMD ") + 4:]


# --- the compose file ----------------------------------------------------------------------

def check_compose(stages):
    try:
        compose = yaml.safe_load(read(os.path.join(DOCKER, "compose.yaml")))
    except yaml.YAMLError as error:
        check(False, "compose.yaml parses", error)
        return
    services = compose.get("services", {})
    check(set(services) == set(REPLICAS) | {"nginx", "redis", "prometheus"},
          "compose: services are the three replicas, nginx, redis and prometheus", list(services))
    image_env = image_environment(stages["runtime"])
    instances = set()
    for name in REPLICAS:
        replica = services.get(name, {})
        build = replica.get("build", {})
        check(build.get("dockerfile") == "docker/Dockerfile" and build.get("target") == "runtime"
              and os.path.normpath(os.path.join(DOCKER, build.get("context", ""))) == ROOT,
              f"compose: {name} is the Dockerfile's runtime stage built from the repository",
              build)
        environment = {k: str(v) for k, v in replica.get("environment", {}).items()}
        for key in ("HALFWAY_BIND", "HALFWAY_PORT"):
            check(environment.get(key, image_env.get(key)) == image_env.get(key),
                  f"compose: {name} keeps the image's {key}", environment.get(key))
        check(re.fullmatch(r"redis://redis:6379(/\d+)?", environment.get("HALFWAY_JOB_STORE", ""))
              is not None, f"compose: {name} uses the redis service as its job store",
              environment.get("HALFWAY_JOB_STORE"))
        instances.add(environment.get("HALFWAY_INSTANCE"))
        check(environment.get("HALFWAY_WORKERS") and environment.get("LP_NUM_THREADS"),
              f"compose: {name} sets its worker count and llvmpipe threads to its CPU quota")
        test = replica.get("healthcheck", {}).get("test", [])
        check(test[:4] == ["CMD", "halfwayd", "--probe",
                           f"http://127.0.0.1:{image_env.get('HALFWAY_PORT')}/readyz"],
              f"compose: {name}'s health check is the image's probe of /readyz", test)
        grace = str(replica.get("stop_grace_period", "10s"))
        seconds = float(grace[:-1]) if grace.endswith("s") and grace[:-1].isdigit() else 0
        check(replica.get("stop_signal", "SIGTERM") == "SIGTERM" and seconds > 30,
              f"compose: {name} stops with SIGTERM and a grace past the 30 s drain", grace)
        check(not replica.get("ports"), f"compose: {name} publishes no port (nginx does)")
    check(instances == set(REPLICAS), "compose: each replica has its own HALFWAY_INSTANCE",
          instances)
    nginx = services.get("nginx", {})
    check(nginx.get("build", {}).get("target") == "nginx", "compose: nginx is the nginx stage")
    check("8080:8080" in [str(p) for p in nginx.get("ports", [])], "compose: nginx publishes 8080",
          nginx.get("ports"))
    redis = services.get("redis", {})
    check("--appendonly" in redis.get("command", []) and redis.get("volumes"),
          "compose: redis keeps an append-only file on a volume", redis.get("command"))
    prometheus = services.get("prometheus", {})
    mounts = [str(v) for v in prometheus.get("volumes", [])]
    check(any(m.startswith("./prometheus.yml:/etc/prometheus/prometheus.yml") for m in mounts),
          "compose: prometheus reads docker/prometheus.yml", mounts)
    scrape = yaml.safe_load(read(os.path.join(DOCKER, "prometheus.yml")))
    targets = [t for job in scrape.get("scrape_configs", [])
               if job.get("metrics_path", "/metrics") == "/metrics"
               for group in job.get("static_configs", []) for t in group.get("targets", [])]
    port = image_env.get("HALFWAY_PORT")
    check(sorted(targets) == [f"{name}:{port}" for name in REPLICAS],
          "prometheus.yml: scrapes /metrics of every replica directly", targets)
    upstreams = re.findall(r"^\s*server\s+([^\s{;]+)\s", read(NGINX_CONF), re.MULTILINE)
    check(upstreams == [f"{name}:{port}" for name in REPLICAS],
          "nginx.conf: the upstream is the compose replicas", upstreams)


# --- nginx ---------------------------------------------------------------------------------

def daemon_defaults(binary):
    """Each flag's default as `halfwayd --help` prints it: {"max-body-bytes": "33554432"}."""
    text = subprocess.run([binary, "--help"], capture_output=True, text=True, timeout=30).stdout
    return dict(re.findall(r"^\s+--([\w-]+)=VALUE .*\(([^()]*)\)$", text, re.MULTILINE))


def nginx_seconds(text, directive):
    match = re.search(rf"^\s*{directive}\s+(\d+)s;", text, re.MULTILINE)
    return int(match.group(1)) if match else None


def check_nginx(binary, scratch):
    text = read(NGINX_CONF)
    folder = os.path.join(scratch, "nginx-t")
    os.makedirs(folder)
    conf = os.path.join(folder, "nginx.conf")
    with open(conf, "w") as file:
        file.write(render_nginx_conf([free_port() for _ in REPLICAS], free_port()))
    result = subprocess.run(nginx_command(conf, folder, test_only=True), capture_output=True,
                            text=True, timeout=30)
    check(result.returncode == 0 and "test is successful" in result.stderr,
          "nginx -t passes on docker/nginx.conf", result.stderr[-1500:])

    defaults = daemon_defaults(binary)
    body = re.search(r"^\s*client_max_body_size\s+(\d+)m;", text, re.MULTILINE)
    check(body and int(body.group(1)) << 20 == int(defaults.get("max-body-bytes", -1)),
          "nginx.conf: client_max_body_size is the daemon's --max-body-bytes",
          (body and body.group(0), defaults.get("max-body-bytes")))
    deadline_s = int(defaults.get("deadline-ms", 0)) / 1000
    read_timeout = nginx_seconds(text, "proxy_read_timeout")
    check(read_timeout is not None and deadline_s < read_timeout <= deadline_s + 10,
          "nginx.conf: proxy_read_timeout a little past the daemon's default deadline",
          (read_timeout, deadline_s))
    check(nginx_seconds(text, "proxy_next_upstream_timeout") == deadline_s,
          "nginx.conf: no retry starts past the deadline", deadline_s)
    check(nginx_seconds(text, "proxy_send_timeout") ==
          int(defaults.get("body-timeout-ms", 0)) / 1000,
          "nginx.conf: proxy_send_timeout is the daemon's --body-timeout-ms")
    keepalive = nginx_seconds(text, "keepalive_timeout")
    check(keepalive is not None and keepalive < int(defaults.get("idle-timeout-ms", 0)) / 1000,
          "nginx.conf: upstream keep-alive ends before the daemon's --idle-timeout-ms", keepalive)

    # No replica up: nginx's own failure is the contract's 503 queue_full with Retry-After.
    # The same nginx is the probe's 503 afterwards; the caller stops it.
    nginx = Nginx([free_port() for _ in REPLICAS], scratch, name="nginx-alone")
    try:
        connection = http.client.HTTPConnection("127.0.0.1", nginx.port, timeout=30)
        connection.request("POST", "/v1/render", body=b"{}",
                           headers={"Content-Type": "application/json", "X-Request-Id": "probe-1"})
        response = connection.getresponse()
        document = json.loads(response.read() or b"{}")
        check(response.status == 503 and document.get("code") == "queue_full" and
              document.get("status") == 503 and response.getheader("Retry-After") == "1" and
              response.getheader("Content-Type") == "application/problem+json" and
              response.getheader("X-Request-Id") == "probe-1",
              "nginx with no replica: 503 queue_full problem document, Retry-After, request id",
              (response.status, document, response.getheaders()))
        connection.close()
    except Exception:
        nginx.stop()
        raise
    return nginx


# --- packages --------------------------------------------------------------------------------

def installed_packages():
    """{package: set of packages it depends on (installed alternatives, virtuals resolved)}."""
    output = subprocess.run(
        ["dpkg-query", "-W", "-f", "${Package}\x1f${Depends}, ${Pre-Depends}\x1f${Provides}"
         "\x1f${db:Status-Abbrev}\n"], capture_output=True, text=True, check=True).stdout
    raw, providers = {}, {}
    for line in output.splitlines():
        name, depends, provides, status = line.split("\x1f")
        if not status.startswith("ii"):
            continue
        raw[name] = depends
        for virtual in provides.split(","):
            virtual = re.sub(r"\(.*?\)|:\w+", "", virtual).strip()
            if virtual:
                providers.setdefault(virtual, set()).add(name)
    graph = {}
    for name, depends in raw.items():
        wanted = set()
        for group in depends.split(","):
            for alternative in group.split("|"):
                alternative = re.sub(r"\(.*?\)|\[.*?\]|:\w+", "", alternative).strip()
                if alternative in raw:
                    wanted.add(alternative)
                wanted |= providers.get(alternative, set())
        graph[name] = wanted
    return graph


def closure(graph, roots):
    seen, stack = set(), list(roots)
    while stack:
        name = stack.pop()
        if name not in seen:
            seen.add(name)
            stack.extend(graph.get(name, ()))
    return seen


def owning_packages(paths):
    """{path: the Debian package that ships it, or None}, from one `dpkg -S` over every
    spelling of each path (merged /usr: dpkg may have recorded /lib/... or /usr/lib/..., and
    the symlink or its target)."""
    spellings = {}
    for path in paths:
        candidates = [path, os.path.realpath(path)]
        for candidate in list(candidates):
            if candidate.startswith("/usr/lib/"):
                candidates.append(candidate[4:])
            elif candidate.startswith("/lib/"):
                candidates.append("/usr" + candidate)
        spellings[path] = candidates
    every = sorted({c for candidates in spellings.values() for c in candidates})
    # Exit status 1 when some spelling is unknown to dpkg, which most alternatives are.
    output = subprocess.run(["dpkg", "-S", *every], capture_output=True, text=True).stdout
    owner_of = {}
    for line in output.splitlines():
        packages, _, path = line.partition(": ")
        owner_of[path] = packages.split(",")[0].split(":")[0].strip()
    return {path: next((owner_of[c] for c in candidates if c in owner_of), None)
            for path, candidates in spellings.items()}


def linked_libraries(binary):
    output = subprocess.run(["ldd", binary], capture_output=True, text=True, check=True).stdout
    check("not found" not in output, "ldd: every library halfwayd links resolves", output)
    return sorted(set(re.findall(r"=> (/\S+)", output)))


def needed_names(binary):
    output = subprocess.run(["readelf", "-d", binary], capture_output=True, text=True).stdout
    return set(re.findall(r"\(NEEDED\)\s+Shared library: \[(\S+)\]", output))


def loaded_libraries(pid):
    with open(f"/proc/{pid}/maps") as file:
        return sorted({line.split()[-1] for line in file
                       if ".so" in line and line.split()[-1].startswith("/")})


def check_packages(binary, mapped, tool=None):
    runtime = package_list("packages-runtime.txt")
    graph = installed_packages()
    missing = [p for p in runtime if p not in graph]
    check(not missing, "packages-runtime.txt: every package is installed here (so it exists)",
          missing)
    covered = closure(graph, runtime)
    linked = linked_libraries(binary)
    owners = owning_packages(sorted(set(linked) | set(mapped)))
    uncovered = {path: owner for path, owner in owners.items()
                 if owner is None or owner not in covered}
    check(not uncovered, "packages-runtime.txt covers every library halfwayd links or loads "
          "(ldd and /proc/PID/maps, each file's package a listed one or a dependency of one)",
          uncovered)
    needed = needed_names(binary)
    direct = {owners[p] for p in linked if os.path.basename(p) in needed}
    if tool:  # the image ships the tool too: what it links must be there, and explains a package
        tool_linked = linked_libraries(tool)
        tool_owners = owning_packages(tool_linked)
        check(all(o is not None and o in covered for o in tool_owners.values()),
              "packages-runtime.txt covers every library the halfway tool links", tool_owners)
        tool_needed = needed_names(tool)
        direct |= {tool_owners[p] for p in tool_linked if os.path.basename(p) in tool_needed}
    loaded = {owners[p] for p in mapped}
    unexplained = [p for p in runtime if p not in direct and p not in loaded]
    check(not unexplained, "packages-runtime.txt: each package owns a library halfwayd needs "
          "directly or loads", unexplained)
    linked_files = {os.path.realpath(p) for p in linked}
    dlopened = sorted({owners[p] for p in mapped if os.path.realpath(p) not in linked_files})
    check("libegl-mesa0" in loaded and "libgl1-mesa-dri" in loaded,
          "the daemon loaded Mesa's EGL vendor and DRI driver (what ldd cannot see)", dlopened)
    print(f"container: {len(linked)} linked and {len(mapped)} loaded libraries from "
          f"{len(set(owners.values()))} packages; loaded at run time only: {', '.join(dlopened)}")


# --- the daemon as the image runs it ---------------------------------------------------------

def unprivileged_prefix():
    """setpriv to nobody when root (the image's USER is a system user without a home or a
    shell, as nobody is); the current user otherwise, who is unprivileged already."""
    if os.geteuid() != 0:
        return []
    return ["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups", "--"]


def process_uid(pid):
    with open(f"/proc/{pid}/status") as file:
        for line in file:
            if line.startswith("Uid:"):
                return int(line.split()[1])
    return None


def check_image_run(binary, stages, scratch):
    environment = image_environment(stages["runtime"])
    port = free_port()
    # Only the image's environment, with the port moved off 8080 (which may be taken here):
    # the HEALTHCHECK follows HALFWAY_PORT as it would in the image.
    environment["HALFWAY_PORT"] = str(port)
    bin_dir = os.path.join(scratch, "bin")
    os.makedirs(bin_dir)
    os.symlink(os.path.abspath(binary), os.path.join(bin_dir, "halfwayd"))
    env = {"PATH": f"{bin_dir}:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin",
           "HOME": "/nonexistent", **environment}
    log = tempfile.TemporaryFile()
    process = subprocess.Popen([*unprivileged_prefix(), "halfwayd"], env=env, cwd="/",
                               stdout=subprocess.PIPE, stderr=log, stdin=subprocess.DEVNULL)
    mapped = []
    try:
        line = [b""]
        reader = threading.Thread(target=lambda: line.__setitem__(0, process.stdout.readline()),
                                  daemon=True)
        reader.start()
        reader.join(60)
        check(line[0].decode().strip() == f"listening on http://0.0.0.0:{port}",
              "image run: listens on 0.0.0.0 at HALFWAY_PORT", line[0])
        uid = process_uid(process.pid)
        check(uid is not None and uid != 0, "image run: the daemon runs unprivileged", uid)
        probe = healthcheck_command(stages)
        ready = False
        deadline = time.monotonic() + 30  # the HEALTHCHECK's start period
        while time.monotonic() < deadline and not ready:
            result = subprocess.run([*unprivileged_prefix(), "/bin/sh", "-c", probe], env=env,
                                    cwd="/", capture_output=True, text=True, timeout=10)
            ready = result.returncode == 0
            if not ready:
                time.sleep(0.2)
        check(ready, "image run: the HEALTHCHECK command exits 0 once ready",
              (result.returncode, result.stdout, result.stderr))
        check(result.stdout.startswith("HTTP 200 OK\n") and '"status":"ready"' in
              result.stdout.replace(" ", ""), "image run: the probe prints the /readyz answer",
              result.stdout[:300])
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        connection.request("POST", "/v1/render", body=read(os.path.join(
            ROOT, "protocol", "default_scene.json")).encode(),
            headers={"Content-Type": "application/json"})
        response = connection.getresponse()
        image = response.read()
        check(response.status == 200 and image.startswith(b"\x89PNG"),
              "image run: renders the default scene as an unprivileged user without a home",
              response.status)
        connection.close()
        mapped = loaded_libraries(process.pid)
        process.terminate()  # STOPSIGNAL SIGTERM
        check(process.wait(60) == 0, "image run: SIGTERM drains and exits 0")
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        log.seek(0)
        if daemon_support.failed:
            print(log.read().decode(errors="replace")[-2000:])
    return mapped


# --- halfwayd --probe ------------------------------------------------------------------------

def probe(binary, *args, timeout=30):
    started = time.monotonic()
    result = subprocess.run([binary, *args], capture_output=True, text=True, timeout=timeout,
                            env={"PATH": os.environ.get("PATH", "")})
    return result.returncode, result.stdout, result.stderr, time.monotonic() - started


class SilentServer:
    """Accepts connections and never answers: a hung replica."""

    def __init__(self):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.port = self.sock.getsockname()[1]


def wait_ready(port, timeout=60):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            connection = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
            connection.request("GET", "/readyz")
            if connection.getresponse().status == 200:
                return True
        except (OSError, http.client.HTTPException):
            pass
        time.sleep(0.05)
    return False


def check_probe(binary, nginx_alone):
    """Every case at once (each probe is a process of its own: loading halfwayd's libraries
    is most of its time)."""
    replica = Replica(binary, "probe-target", ["--workers=1"]).start()
    silent = SilentServer()
    try:
        check(wait_ready(replica.port), "probe: the target daemon is ready")
        base = f"http://127.0.0.1:{replica.port}"
        cases = {
            "readyz": ["--probe", base + "/readyz"],
            "healthz": [f"--probe={base}/healthz", "--probe-timeout-ms=5000"],
            "404": ["--probe", base + "/no-such-path"],
            "503": ["--probe", f"http://127.0.0.1:{nginx_alone.port}/readyz"],
            "closed": ["--probe", f"http://127.0.0.1:{free_port()}/readyz"],
            "silent": ["--probe", f"http://127.0.0.1:{silent.port}/", "--probe-timeout-ms",
                       "300"],
        }
        usage = [["--probe", "https://127.0.0.1/readyz"], ["--probe", "http://h:0/"],
                 ["--probe"], ["--probe", "http://h/", "--port", "1"],
                 ["--probe", "http://h/", "--probe-timeout-ms", "0"]]
        for number, args in enumerate(usage):
            cases[f"usage {number}"] = args
        results = {}
        threads = [threading.Thread(target=lambda n=name, a=args: results.__setitem__(
            n, probe(binary, *a))) for name, args in cases.items()]
        # The probe reads no HALFWAY_* setting: a value the daemon would refuse changes nothing.
        threads.append(threading.Thread(target=lambda: results.__setitem__(
            "environment", subprocess.run([binary, "--probe", base + "/healthz"],
                                          capture_output=True, text=True, timeout=30,
                                          env={"HALFWAY_PORT": "not-a-port"}).returncode)))
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(60)
    finally:
        silent.sock.close()
        replica.stop()
    code, out, err, _ = results["readyz"]
    check(code == 0 and out.startswith("HTTP 200 OK\n") and '"ready"' in out,
          "probe: /readyz of a live daemon exits 0 and prints the answer", (code, out[:200], err))
    code, out, err, _ = results["healthz"]
    check(code == 0 and '"ok"' in out, "probe: /healthz exits 0", (code, out, err))
    code, out, err, _ = results["404"]
    check(code == 1 and out.startswith("HTTP 404"), "probe: a 404 exits 1", (code, out, err))
    code, out, err, _ = results["503"]
    check(code == 1 and out.startswith("HTTP 503"), "probe: a 503 exits 1 (nginx, no replica)",
          (code, out, err))
    code, out, err, elapsed = results["closed"]
    check(code == 1 and "connect" in err, "probe: a closed port exits 1", (code, err, elapsed))
    code, out, err, elapsed = results["silent"]
    check(code == 1 and "within 300 ms" in err, "probe: a server that never answers exits 1 at "
          "the timeout", (code, err, elapsed))
    check(results["environment"] == 0, "probe: ignores the daemon's environment")
    for number, args in enumerate(usage):
        code, out, err, _ = results[f"usage {number}"]
        check(code == 2 and "usage: halfwayd --probe" in err,
              f"probe: {args[1:]} is a usage error (exit 2)", (code, err))


def timed(what, function, *args):
    started = time.monotonic()
    result = function(*args)
    print(f"container: {what} {time.monotonic() - started:.1f} s", flush=True)
    return result


def main():
    started = time.monotonic()
    binary = sys.argv[1]
    with tempfile.TemporaryDirectory() as scratch:
        os.chmod(scratch, 0o755)  # the unprivileged daemon reaches its PATH folder in it
        stages = check_dockerfile()
        check_compose(stages)
        nginx_alone = timed("nginx", check_nginx, binary, scratch)
        try:
            timed("probe", check_probe, binary, nginx_alone)
        finally:
            nginx_alone.stop()
        mapped = timed("image run", check_image_run, binary, stages,
                       os.path.join(scratch, "image"))
        timed("packages", check_packages, binary, mapped,
              sys.argv[2] if len(sys.argv) > 2 else None)
    print(f"container: {daemon_support.passed} passed, {daemon_support.failed} failed ({time.monotonic() - started:.1f} s)")
    return 1 if daemon_support.failed else 0


if __name__ == "__main__":
    sys.exit(main())
