# server: the halfwayd daemon on Boost.Beast / Boost.Asio: listener, the transport session, the
# route table and its endpoints, the bounded job queue, the render workers (each owning its GL
# context on its own thread), signals and the one mapping from protocol error codes to HTTP
# statuses. See docs/daemon.md.
find_package(Boost 1.81 REQUIRED)
find_package(Threads REQUIRED)

# The HTTP/1.1 client of the daemon's command-line clients (halfwayd --probe, halfway render
# --server): sockets stay in server/, and the tool links this alone, not the daemon.
add_library(halfway_http_client src/http/http_client.cpp)
add_library(halfway::http_client ALIAS halfway_http_client)
target_include_directories(halfway_http_client PUBLIC include)
target_link_libraries(halfway_http_client PRIVATE Boost::headers Threads::Threads)
target_compile_definitions(halfway_http_client PRIVATE BOOST_ASIO_NO_DEPRECATED)
halfway_target_defaults(halfway_http_client)

add_library(halfway_server
    src/app/app_state.cpp
    src/app/server_config.cpp
    src/app/settings.cpp
    src/daemon/probe.cpp
    src/daemon/server.cpp
    src/endpoints/halfway_routes.cpp
    src/endpoints/jobs_endpoint.cpp
    src/endpoints/mesh_import.cpp
    src/endpoints/meshes_endpoint.cpp
    src/endpoints/operations_endpoint.cpp
    src/endpoints/render_endpoint.cpp
    src/endpoints/render_request.cpp
    src/endpoints/static_endpoint.cpp
    src/http/cors.cpp
    src/http/http_negotiation.cpp
    src/http/http_problem.cpp
    src/http/http_session.cpp
    src/http/listener.cpp
    src/http/responses.cpp
    src/http/route_table.cpp
    src/http/static_files.cpp
    src/jobs/fault_injection.cpp
    src/jobs/job_queue.cpp
    src/jobs/job_store.cpp
    src/jobs/local_job_service.cpp
    src/jobs/redis_client.cpp
    src/jobs/redis_job_consumer.cpp
    src/jobs/redis_job_fields.cpp
    src/jobs/redis_job_service.cpp
    src/jobs/render_flights.cpp
    src/jobs/result_cache.cpp
    src/jobs/scene_pricing.cpp
    src/jobs/worker_pool.cpp
    src/meshes/mesh_library.cpp
    src/meshes/model_import_process.cpp
    src/ops/build_info.cpp
    src/ops/canary.cpp
    src/ops/error_pages.cpp
    src/ops/logger.cpp
    src/ops/metrics.cpp
    src/ops/openapi_document.cpp
)
add_library(halfway::server ALIAS halfway_server)
target_include_directories(halfway_server PUBLIC include PRIVATE src)
# Boost::headers is an imported target, so its include directory is a SYSTEM one and Beast's own
# warnings never meet -Werror.
# hiredis (Debian's libhiredis-dev): the shared job store's client (redis_client.hpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(hiredis REQUIRED IMPORTED_TARGET hiredis)
target_link_libraries(halfway_server PUBLIC halfway::renderer halfway::http_client Boost::headers
                                            Threads::Threads
                                     PRIVATE PkgConfig::hiredis)
target_compile_definitions(halfway_server PUBLIC BOOST_ASIO_NO_DEPRECATED
                                          PRIVATE HALFWAY_VERSION="${PROJECT_VERSION}")
halfway_target_defaults(halfway_server)
# The OpenAPI 3.1 description; /v1/openapi.json serves it with the scene schema bundled in
# (openapi_document.cpp). route_table_test holds it to the routes.
halfway_embed(TARGET halfway_server NAMESPACE halfway::server SYMBOL openapi_json
              FILE openapi.json)
# The shared job store's Lua scripts (server/src/jobs/redis_scripts.hpp), loaded into Redis by
# redis_job_service.
foreach(script prelude add start finish cancel view heartbeat)
    halfway_embed(TARGET halfway_server NAMESPACE halfway::server::redis_scripts
                  SYMBOL ${script}_lua FILE src/jobs/redis_scripts/${script}.lua)
endforeach()

add_executable(halfwayd src/daemon/halfwayd_main.cpp)
target_link_libraries(halfwayd PRIVATE halfway::server)
target_compile_definitions(halfwayd PRIVATE HALFWAY_VERSION="${PROJECT_VERSION}")
halfway_target_defaults(halfwayd)
