#pragma once

#include <string_view>

// The Lua scripts of the shared job store, each a file in jobs/redis_scripts/ compiled into
// halfway_server by halfway_embed (server/CMakeLists.txt). A script runs as the prelude
// followed by its body (redis_job_service.cpp, script_source); the bytes are the files' own,
// so that the SHA1 Redis caches a script under is the file's.
namespace halfway::server::redis_scripts {

// What every script starts with. Every script gets the same KEYS (job record, stream, stream
// bytes, results, results bytes, charges) and starts its ARGV with (id, group, retention ms,
// result byte bound, job key prefix); its own arguments follow from ARGV[6]. TIME is Redis's
// clock, so replicas never compare their own clocks.
std::string_view prelude_lua();

// POST. ARGV[6..]: format, etag, deadline ms, poster, scene, max length, max bytes.
std::string_view add_lua();

// A consumer takes a job from the stream. ARGV[6..]: entry, instance, max deliveries, scene
// bytes.
std::string_view start_lua();

// A worker's outcome. ARGV[6..]: entry, scene bytes, then field, value pairs.
std::string_view finish_lua();

// DELETE: a live job is cancelled, an ended one removed.
std::string_view cancel_lua();

// GET. ARGV[6..]: the fields to read. Returns {1 if this read decided the deadline, fields}.
std::string_view view_lua();

// ARGV[6..]: instance, then (id, entry) pairs. Renews this replica's claim on the entries
// (XCLAIM with idle 0 resets their idle time) and returns each job's status ('gone': expired
// or removed).
std::string_view heartbeat_lua();

} // namespace halfway::server::redis_scripts
