# halfwayd as a container image (docs/scaling.md, "The image"). From the repository root:
#
#   docker build -f docker/Dockerfile -t halfway .                 # the daemon (Mesa llvmpipe)
#   docker build -f docker/Dockerfile --target nginx -t halfway-nginx .   # nginx in front
#   docker run --rm -p 8080:8080 halfway
#
# The package lists are docker/packages-build.txt and docker/packages-runtime.txt, the same
# files run.sh installs from, so the image and a Debian 12 machine build and run alike.
# tests/integration/check_container.py checks on the host what this image would do (no Docker
# engine runs where the tests run): the runtime list covers every library halfwayd links, the
# daemon serves as an unprivileged user with this environment, and the HEALTHCHECK's probe
# answers.

ARG DEBIAN_IMAGE=debian:12-slim

# --- build: compilers and -dev packages, never shipped -------------------------------------
FROM ${DEBIAN_IMAGE} AS build
COPY docker/packages-build.txt /tmp/packages-build.txt
RUN apt-get update \
 && sed 's/#.*//' /tmp/packages-build.txt | xargs \
        env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHALFWAY_BUILD_TESTS=OFF \
 && cmake --build /build --target halfwayd halfway halfway-egl-probe halfway-import-worker \
 && install -D -s -m 0755 /build/server/halfwayd /out/usr/local/bin/halfwayd \
 && install -D -s -m 0755 /build/tools/halfway /out/usr/local/bin/halfway \
 && install -D -s -m 0755 /build/tools/halfway-egl-probe /out/usr/local/bin/halfway-egl-probe \
 && install -D -s -m 0755 /build/tools/halfway-import-worker \
        /out/usr/local/bin/halfway-import-worker \
 && mkdir -p /out/usr/local/share/halfway \
 && cp -r clients/web /out/usr/local/share/halfway/web

# --- runtime: the shared libraries halfwayd links and nothing else --------------------------
FROM ${DEBIAN_IMAGE} AS runtime
COPY docker/packages-runtime.txt /tmp/packages-runtime.txt
RUN apt-get update \
 && sed 's/#.*//' /tmp/packages-runtime.txt | xargs \
        env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /tmp/packages-runtime.txt \
 && useradd --system --uid 10001 --user-group --home-dir /nonexistent --no-create-home \
        --shell /usr/sbin/nologin halfway
COPY --from=build /out/ /
# halfwayd listens on 127.0.0.1 by default; in a container the port must be reachable from
# the container's network. Every flag can be given as HALFWAY_NAME (docs/daemon.md).
# Worker count and llvmpipe threads come from the cores the process sees, which is the host's
# whatever CPU quota the container has: set HALFWAY_WORKERS and LP_NUM_THREADS to the quota
# (docs/scaling.md).
ENV HALFWAY_BIND=0.0.0.0 \
    HALFWAY_PORT=8080
USER halfway
EXPOSE 8080
# /readyz: every worker's canary passed, the queue has room, no drain begun. The probe is
# halfwayd itself (an HTTP/1.1 GET, exit 0 on 2xx), so the image needs no curl. Shell form so
# that a changed HALFWAY_PORT is followed. Every 30 s: each probe is a process that loads
# halfwayd's shared libraries (OpenImageIO's tree), about 0.5 s of CPU (docs/scaling.md).
HEALTHCHECK --interval=30s --timeout=3s --start-period=30s --retries=3 \
    CMD halfwayd --probe "http://127.0.0.1:${HALFWAY_PORT}/readyz" --probe-timeout-ms 2000
# SIGTERM drains: /readyz 503, the listener closes, running renders finish (at most
# --drain-timeout-ms, 30 s); give `docker stop` a longer grace (compose: stop_grace_period).
# halfwayd handles the signal itself as PID 1, so no init is needed: its only children, the
# importer processes of model uploads (halfway-import-worker, found next to halfwayd), are
# waited for by halfwayd itself.
STOPSIGNAL SIGTERM
ENTRYPOINT ["halfwayd"]

# --- gpu: the same image for NVIDIA GPUs through the NVIDIA container toolkit (UNTESTED: no
# GPU or Docker engine was at hand where this was written). The toolkit mounts the driver's
# libEGL_nvidia and its glvnd vendor file when the graphics capability is asked for; glvnd
# (libegl1, in the runtime list) then lists the NVIDIA EGL devices before Mesa's (vendor file
# 10_nvidia.json sorts before 50_mesa.json). The device is named by index, not left to `auto`:
# without /dev/dri in the container the NVIDIA device shows no DRM node, and `auto` would fall
# back to llvmpipe on the CPU. Build and run with
#   docker build -f docker/Dockerfile --target gpu -t halfway-gpu .
#   docker run --rm --gpus all -p 8080:8080 halfway-gpu
# then check that `GET /v1/info` says NVIDIA in gl_vendor; `docker run --rm --gpus all
# --entrypoint halfway-egl-probe halfway-gpu` lists every EGL device tried, for a machine with
# several GPUs (HALFWAY_EGL_DEVICE=1, ...).
FROM runtime AS gpu
ENV NVIDIA_VISIBLE_DEVICES=all \
    NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility \
    HALFWAY_EGL_DEVICE=0

# --- nginx in front of the replicas: Debian 12's nginx (the version the tests run) with
# docker/nginx.conf. Its upstream names the compose services replica-1..3 on port 8080.
FROM ${DEBIAN_IMAGE} AS nginx
RUN apt-get update \
 && env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends nginx \
 && rm -rf /var/lib/apt/lists/* \
 && ln -sf /dev/stdout /var/log/nginx/access.log \
 && ln -sf /dev/stderr /var/log/nginx/error.log
COPY docker/nginx.conf /etc/nginx/nginx.conf
EXPOSE 8080
STOPSIGNAL SIGQUIT
CMD ["nginx", "-g", "daemon off;"]

# The default target is the daemon, not the last stage.
FROM runtime
