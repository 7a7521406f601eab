#pragma once

// What a sanitizer build changes that the daemon must know of at run time. GCC defines
// __SANITIZE_ADDRESS__ / __SANITIZE_THREAD__; Clang answers __has_feature.

#include <cstddef> // defines __GLIBC__ where the C library is glibc

#if defined(__has_feature)
#define HALFWAY_HAS_FEATURE(name) __has_feature(name)
#else
#define HALFWAY_HAS_FEATURE(name) 0
#endif

namespace halfway::server {

inline constexpr bool built_with_address_sanitizer =
#if defined(__SANITIZE_ADDRESS__) || HALFWAY_HAS_FEATURE(address_sanitizer)
    true;
#else
    false;
#endif

inline constexpr bool built_with_thread_sanitizer =
#if defined(__SANITIZE_THREAD__) || HALFWAY_HAS_FEATURE(thread_sanitizer)
    true;
#else
    false;
#endif

// Both replace malloc with their own allocator, of which glibc's statistics know nothing.
inline constexpr bool allocator_is_glibc_malloc =
#if defined(__GLIBC__)
    !built_with_address_sanitizer && !built_with_thread_sanitizer;
#else
    false;
#endif

} // namespace halfway::server
