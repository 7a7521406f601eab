# Prometheus for docker/compose.yaml: every replica's /metrics (docs/daemon.md lists the
# metrics), scraped directly rather than through nginx, which would answer from one replica
# at a time. `instance` is the replica's compose service name.
global:
  scrape_interval: 5s
  evaluation_interval: 5s

scrape_configs:
  - job_name: halfway
    metrics_path: /metrics
    static_configs:
      - targets: ["replica-1:8080", "replica-2:8080", "replica-3:8080"]
