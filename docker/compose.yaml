# Three halfwayd replicas behind nginx, sharing a Redis job store, scraped by Prometheus
# (docs/scaling.md, "Running the compose file"). From the repository root:
#
#   docker compose -f docker/compose.yaml up --build -d
#   curl --data-binary @protocol/default_scene.json -H 'Content-Type: application/json' \
#        -o out.png http://127.0.0.1:8080/v1/render
#   open http://127.0.0.1:9090 (Prometheus; try sum(halfway_queue_depth))
#
# tests/integration/check_container.py checks this file's services, ports, health checks and
# environment against docker/Dockerfile and docker/nginx.conf (no Docker engine runs where the
# tests run).
name: halfway

x-replica: &replica
  build:
    context: ..
    dockerfile: docker/Dockerfile
    target: runtime
  image: halfway:latest
  depends_on:
    redis:
      condition: service_healthy
  # The image's HEALTHCHECK, restated so that compose shows it: /readyz through halfwayd's own
  # probe (no curl in the image; each run costs about 0.5 s of CPU, hence 30 s).
  healthcheck:
    test: ["CMD", "halfwayd", "--probe", "http://127.0.0.1:8080/readyz", "--probe-timeout-ms", "2000"]
    interval: 30s
    timeout: 3s
    start_period: 30s
    retries: 3
  # SIGTERM drains for up to --drain-timeout-ms (30 s) before halfwayd exits; docker's default
  # grace of 10 s would cut running renders off with SIGKILL.
  stop_signal: SIGTERM
  stop_grace_period: 35s
  restart: unless-stopped
  expose:
    - "8080"
  # Each replica gets two cores; the worker count and llvmpipe's threads are set to match,
  # since inside a container halfwayd sees the host's core count, not its quota.
  cpus: 2
  environment: &replica-environment
    HALFWAY_BIND: 0.0.0.0
    HALFWAY_PORT: "8080"
    HALFWAY_WORKERS: "2"
    LP_NUM_THREADS: "2"
    HALFWAY_JOB_STORE: redis://redis:6379/0

services:
  replica-1:
    <<: *replica
    environment:
      <<: *replica-environment
      HALFWAY_INSTANCE: replica-1
  replica-2:
    <<: *replica
    environment:
      <<: *replica-environment
      HALFWAY_INSTANCE: replica-2
  replica-3:
    <<: *replica
    environment:
      <<: *replica-environment
      HALFWAY_INSTANCE: replica-3

  nginx:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: nginx
    image: halfway-nginx:latest
    depends_on:
      - replica-1
      - replica-2
      - replica-3
    ports:
      - "8080:8080"
    restart: unless-stopped

  # The shared job store. Append-only file, fsync every second: a restart keeps every job
  # acknowledged more than a second before it (docs/scaling.md, the guarantees).
  redis:
    image: redis:7.0-bookworm
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 2s
      retries: 5
    restart: unless-stopped

  prometheus:
    image: prom/prometheus:v2.45.0
    volumes:
      - ./prometheus.yml:/etc/prometheus/prometheus.yml:ro
    ports:
      - "9090:9090"
    depends_on:
      - replica-1
      - replica-2
      - replica-3
    restart: unless-stopped

volumes:
  redis-data:
