# HALFWAY_BUILD_VERSION: the version `halfway --version`, `halfwayd --version`, GET /v1/info and
# halfway_build_info report: the project version, and when the source is a git checkout with
# git installed, what `git describe --always --dirty` says at configure time, as semver build
# metadata (0.1.0+a7dc7ff, 0.1.0+a7dc7ff-dirty with uncommitted changes). A tree without git
# (a source tarball, the container build) reports the project version alone. ETags keep the
# project version (app_state::renderer_version), so a commit alone invalidates no cached image.
set(HALFWAY_BUILD_VERSION "${PROJECT_VERSION}")
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS "${PROJECT_SOURCE_DIR}/.git")
    execute_process(COMMAND "${GIT_EXECUTABLE}" describe --always --dirty
                    WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
                    OUTPUT_VARIABLE halfway_git_describe
                    OUTPUT_STRIP_TRAILING_WHITESPACE
                    ERROR_QUIET
                    RESULT_VARIABLE halfway_git_result)
    if(halfway_git_result EQUAL 0 AND halfway_git_describe MATCHES "^[0-9A-Za-z.-]+$")
        set(HALFWAY_BUILD_VERSION "${PROJECT_VERSION}+${halfway_git_describe}")
    endif()
endif()
message(STATUS "halfway version ${HALFWAY_BUILD_VERSION}")
# Into one generated source of halfway_protocol (protocol/build_version.hpp), not a definition on
# every target's command line: a new description recompiles that file alone.
configure_file("${CMAKE_CURRENT_LIST_DIR}/build_version.cpp.in"
               "${PROJECT_BINARY_DIR}/generated/build_version.cpp" @ONLY)
