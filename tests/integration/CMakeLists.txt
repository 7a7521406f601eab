# The integration tier: halfwayd (and the tools, nginx, redis-server, Chromium) as processes,
# driven from outside over sockets. Every script here takes the binaries it runs as arguments.
set(halfway_test_tier integration)

add_subdirectory(daemon)
add_subdirectory(cli)
add_subdirectory(examples)
add_subdirectory(pixel_identity)

# The daemon's log: --log-format json (every stderr line one object; a request's fields true to
# what the client saw, a cache hit among them), HALFWAY_LOG_FORMAT, the text format's timestamps.
add_test(NAME daemon_logs
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_logs.py
                 $<TARGET_FILE:halfwayd>)
set_tests_properties(daemon_logs PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 300)

# The transport under pressure and against odd requests, over raw sockets: --max-connections,
# descriptor exhaustion (no log flood, no spinning), the request-body byte budget with RSS
# sampled, Host and obs-fold strictness, chunk extensions and trailers, screening before 100
# Continue, and dotfiles of --static.
add_test(NAME transport
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_transport.py
                 $<TARGET_FILE:halfwayd>)
set_tests_properties(transport PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 300)

# Admission: the cost model's refusal (422 too_costly), the queue's cost and byte bounds, and
# /healthz during 8 concurrent 30 MiB uploads (parsing off the I/O thread).
add_test(NAME admission
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_admission.py
                 $<TARGET_FILE:halfwayd> $<TARGET_FILE:halfway>)
# Alone: its /healthz p99 is a latency measurement, not to be shared with another test's load.
set_tests_properties(admission PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 600 RUN_SERIAL TRUE)

# Meshes uploaded once and named by reference: POST/GET/HEAD/DELETE /v1/meshes, renders by
# {"ref"} byte-identical to inline ones, unknown_mesh, LRU eviction in a small store (~10 s).
add_test(NAME meshes
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_meshes.py
                 $<TARGET_FILE:halfwayd>)
set_tests_properties(meshes PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 300)

# The render workers: a started render stopped within 100 ms of its client going away or its
# deadline, the watchdog replacing a hung worker (and --abort-on-hang), injected faults failing
# only their own job.
add_test(NAME workers
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_workers.py
                 $<TARGET_FILE:halfwayd>)
# Alone: the 100 ms it asserts is a latency, not to be shared with another test's load.
set_tests_properties(workers PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 300 RUN_SERIAL TRUE)

# SIGTERM: queued asynchronous jobs are cancelled, the running one finishes, exit 0.
add_test(NAME shutdown
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_shutdown.py
                 $<TARGET_FILE:halfwayd>)
set_tests_properties(shutdown PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 300)

# clients/python (halfway_client) and its CLI against the daemon: renders, problem documents as
# HalfwayError, validate, jobs, 503 retried on a full queue, `pip install` offline.
add_test(NAME python_client
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_python_client.py
                 $<TARGET_FILE:halfwayd>)
set_tests_properties(python_client PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 300)

# clients/loadtest: halfway_load.py (driving bench_load) with a user's scene file, closed and open
# loop, its report, errors and plot; halfway.lua under wrk.
find_program(HALFWAY_WRK wrk PATHS /usr/bin)
add_test(NAME loadtest
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_loadtest.py
                 $<TARGET_FILE:halfwayd> $<TARGET_FILE:bench_load> ${HALFWAY_WRK})
set_tests_properties(loadtest PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 300)

# The shared job store (--job-store redis://): two replicas over a redis-server the test starts
# on a free loopback port: reads across replicas, DELETE across, a SIGKILLed holder's job claimed
# and finished by the other, --max-deliveries, the stream's bounds, Redis stopped and restarted.
find_program(HALFWAY_REDIS_SERVER redis-server PATHS /usr/bin /usr/sbin)
add_test(NAME redis_jobs
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_redis_jobs.py
                 $<TARGET_FILE:halfwayd> ${HALFWAY_REDIS_SERVER})
# Alone: it asserts a cancellation latency and a claim time.
set_tests_properties(redis_jobs PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 300 RUN_SERIAL TRUE)

# What docker/ would do, checked on the host (no Docker engine here): the compose file, the
# Dockerfile, `nginx -t` on docker/nginx.conf and its numbers against the daemon's defaults, the
# runtime package list against what halfwayd links and loads, the daemon as the image runs it
# (unprivileged, the image's environment, its HEALTHCHECK), and halfwayd --probe.
add_test(NAME container
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_container.py
                 $<TARGET_FILE:halfwayd> $<TARGET_FILE:halfway>)
set_tests_properties(container PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 300)

# Three replicas behind nginx running docker/nginx.conf, on loopback: synchronous renders while
# a replica is SIGKILLed and restarted (none fails with the committed retry policy; without it,
# exactly those in flight on the killed replica); then 300 jobs through nginx to three replicas
# sharing redis-server, one SIGKILLed while it renders, Redis stopped and restarted, every
# acknowledged job done with a single replica's bytes.
add_test(NAME scale_out
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_scale_out.py
                 $<TARGET_FILE:halfwayd> ${HALFWAY_REDIS_SERVER})
# Alone: three daemons and nginx under load, and its kill is timed against renders in flight.
set_tests_properties(scale_out PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 300 RUN_SERIAL TRUE)

# Model bodies of POST /v1/meshes (docs/import.md, "As a mesh upload"): OBJ, STL, PLY and GLB
# stored and rendered by reference, malformed and hostile models refused with bad_model, and
# each importer bound (timeout, memory, output, concurrency, a crash, the body limit) through
# its flag, /healthz answering throughout.
add_test(NAME mesh_import
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_mesh_import.py
                 $<TARGET_FILE:halfwayd>)
set_tests_properties(mesh_import PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 180)
