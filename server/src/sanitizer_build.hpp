#pragma once

// What a sanitizer build changes that the daemon must know of at run time. GCC defines
// __SANITIZE_ADDRESS__ / __SANITIZE_THREAD__; Clang answers __has_feature.

#include <cstddef> // defines __GLIBC__ where the C library is glibc

namespace halfway::server {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool built_with_address_sanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool built_with_address_sanitizer = true;
#else
inline constexpr bool built_with_address_sanitizer = false;
#endif
#else
inline constexpr bool built_with_address_sanitizer = false;
#endif

#if defined(__SANITIZE_THREAD__)
inline constexpr bool built_with_thread_sanitizer = true;
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
inline constexpr bool built_with_thread_sanitizer = true;
#else
inline constexpr bool built_with_thread_sanitizer = false;
#endif
#else
inline constexpr bool built_with_thread_sanitizer = false;
#endif

// Both replace malloc with their own allocator, of which glibc's statistics know nothing.
inline constexpr bool allocator_is_glibc_malloc =
#if defined(__GLIBC__)
    !built_with_address_sanitizer && !built_with_thread_sanitizer;
#else
    false;
#endif

} // namespace halfway::server
