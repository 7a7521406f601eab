// Writes the OpenAPI document exactly as GET /v1/openapi.json serves it (the scene schema
// bundled in) to standard output, for the linter (check_openapi.py); no socket, no GL.

#include <halfway/server/ops/openapi_document.hpp>

#include <iostream>

int main() {
    std::cout << halfway::server::bundled_openapi_json();
    return std::cout ? 0 : 1;
}
