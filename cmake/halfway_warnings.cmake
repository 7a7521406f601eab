# One place for the flags every halfway target gets: warnings (errors in CI), the optional
# sanitizer instrumentation and, for the libFuzzer build, coverage instrumentation. Targets opt
# in with halfway_target_defaults().
add_library(halfway_build_flags INTERFACE)
target_compile_options(halfway_build_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                     -Wconversion -Wno-sign-conversion)
if(HALFWAY_WERROR)
    target_compile_options(halfway_build_flags INTERFACE -Werror)
endif()

# HALFWAY_SANITIZE: OFF, address (AddressSanitizer + UndefinedBehaviorSanitizer; ON means the
# same, as earlier builds spelt it) or thread (ThreadSanitizer, which excludes ASan).
string(TOLOWER "${HALFWAY_SANITIZE}" halfway_sanitize)
if(halfway_sanitize MATCHES "^(on|yes|true|1|address)$")
    set(halfway_sanitize_flags -fsanitize=address,undefined -fno-omit-frame-pointer
                               -fno-sanitize-recover=all)
elseif(halfway_sanitize STREQUAL "thread")
    set(halfway_sanitize_flags -fsanitize=thread -fno-omit-frame-pointer)
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
        # GCC warns that TSan does not model std::atomic_thread_fence, which Boost.Asio's
        # std_fenced_block puts around every handler. The handoff between threads that the
        # fence backs up goes through the scheduler's mutex, which TSan does see (clang's
        # TSan ignores the fence the same way, silently).
        target_compile_options(halfway_build_flags INTERFACE -Wno-tsan)
    endif()
elseif(NOT halfway_sanitize MATCHES "^(off|no|false|0|)$")
    message(FATAL_ERROR "HALFWAY_SANITIZE is OFF, address (or ON) or thread, not '${HALFWAY_SANITIZE}'")
endif()

# HALFWAY_FUZZ: every library gets libFuzzer's coverage instrumentation with ASan + UBSan; the
# fuzz targets under tests/fuzz/ then link the libFuzzer driver (-fsanitize=fuzzer).
if(HALFWAY_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
        message(FATAL_ERROR "HALFWAY_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++-14)")
    endif()
    if(halfway_sanitize_flags)
        message(FATAL_ERROR "HALFWAY_FUZZ brings its own sanitizers: leave HALFWAY_SANITIZE OFF")
    endif()
    set(halfway_sanitize_flags -fsanitize=fuzzer-no-link,address,undefined
                               -fno-omit-frame-pointer -fno-sanitize-recover=all)
endif()

if(halfway_sanitize_flags)
    target_compile_options(halfway_build_flags INTERFACE ${halfway_sanitize_flags})
    target_link_options(halfway_build_flags INTERFACE ${halfway_sanitize_flags})
endif()

function(halfway_target_defaults target)
    target_link_libraries(${target} PRIVATE halfway_build_flags)
endfunction()
