# One place for the flags every halfway target gets: warnings (errors in CI) and the
# optional ASan+UBSan instrumentation. Targets opt in with halfway_target_defaults().
add_library(halfway_build_flags INTERFACE)
target_compile_options(halfway_build_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                     -Wconversion -Wno-sign-conversion)
if(HALFWAY_WERROR)
    target_compile_options(halfway_build_flags INTERFACE -Werror)
endif()
if(HALFWAY_SANITIZE)
    set(halfway_sanitize_flags -fsanitize=address,undefined -fno-omit-frame-pointer
                               -fno-sanitize-recover=all)
    target_compile_options(halfway_build_flags INTERFACE ${halfway_sanitize_flags})
    target_link_options(halfway_build_flags INTERFACE ${halfway_sanitize_flags})
endif()

function(halfway_target_defaults target)
    target_link_libraries(${target} PRIVATE halfway_build_flags)
endfunction()
