#!/usr/bin/env bash
# Stage npm: the tests' Node.js packages, exactly as their lock files say, installed again only
# when a lock file changed.
source "$(dirname "$0")/lib.sh"

# playwright-core for the browser test, exactly as tests/browser/package-lock.json says.
if ! cmp -s tests/browser/package-lock.json tests/browser/node_modules/.installed-lock.json; then
    log "npm ci in tests/browser"
    npm ci --prefix tests/browser --no-audit --no-fund >/dev/null
    cp tests/browser/package-lock.json tests/browser/node_modules/.installed-lock.json
fi
# Redocly CLI for the openapi_lint test, exactly as tests/unit/openapi/package-lock.json says.
if ! cmp -s tests/unit/openapi/package-lock.json tests/unit/openapi/node_modules/.installed-lock.json; then
    log "npm ci in tests/unit/openapi"
    npm ci --prefix tests/unit/openapi --no-audit --no-fund >/dev/null
    cp tests/unit/openapi/package-lock.json tests/unit/openapi/node_modules/.installed-lock.json
fi
