#pragma once

#include <halfway/protocol/error_code.hpp>

#include <string>
#include <string_view>

namespace halfway::server {

// The page a problem document's "type" (/errors/{code}) resolves to, made from the error code
// table (protocol/src/error_code.cpp: title, HTTP status, meaning, what to do), so a code and
// its page cannot disagree. GET /errors/{code} serves one; an unknown code is 404 not_found.
enum class error_page_format { html, markdown };

// text/markdown when Accept asks for it and not for HTML; text/html otherwise (a browser, curl
// without Accept, or anything else).
error_page_format negotiate_error_page(std::string_view accept);

std::string error_page(const protocol::error_code_info& info, error_page_format format);

std::string_view media_type(error_page_format format);

} // namespace halfway::server
