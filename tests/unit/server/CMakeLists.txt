# The daemon's parts that need neither a socket nor a GL context: job tickets, the queue, the
# workers' fault injection, the job store's retention, Accept negotiation, the canary's pixel
# check, single flight, the result cache, the route table, CORS and the shared responses, the
# request screening before a body is read, static file paths, the transport's shared budget and
# the settings table (against docs/daemon.md's table of flags).
halfway_add_gtest(server_test
    SOURCES
        canary_check_test.cpp
        cors_test.cpp
        error_pages_test.cpp
        fault_injection_test.cpp
        http_negotiation_test.cpp
        job_queue_test.cpp
        job_status_test.cpp
        job_store_test.cpp
        job_ticket_test.cpp
        openapi_document_test.cpp
        pool_then_strand_test.cpp
        probe_url_test.cpp
        redis_jobs_test.cpp
        render_flights_test.cpp
        request_screening_test.cpp
        responses_test.cpp
        result_cache_test.cpp
        route_table_test.cpp
        settings_test.cpp
        static_files_test.cpp
        transport_budget_test.cpp
    LIBS halfway::server)
# route_table_test reads the embedded OpenAPI document (server/src/ops/embedded.hpp).
target_include_directories(server_test PRIVATE ${PROJECT_SOURCE_DIR}/server/src)

# The importer subprocess of POST /v1/meshes (server/src/meshes/model_import_process.cpp) against the
# real halfway-import-worker and against stand-in scripts that sleep, crash, detach, echo or
# stop reading. Only that source, so that it builds whatever else of the daemon is changing.
halfway_add_gtest(model_import_process_test
    SOURCES model_import_process_test.cpp ${PROJECT_SOURCE_DIR}/server/src/meshes/model_import_process.cpp
    LIBS nlohmann_json::nlohmann_json)
target_include_directories(model_import_process_test PRIVATE ${PROJECT_SOURCE_DIR}/server/include
                                                              ${PROJECT_SOURCE_DIR}/server/src)
target_compile_definitions(model_import_process_test
    PRIVATE HALFWAY_IMPORT_WORKER="$<TARGET_FILE:halfway-import-worker>")
add_dependencies(model_import_process_test halfway-import-worker)
