-- wrk script for halfwayd: POSTs a scene to /v1/render, moving its first light a little on every
-- request so that neither the result cache nor single flight answers it (every request is a
-- render), and prints the answers by status and by Halfway-Cache at the end.
--
--   wrk -t2 -c8 -d30s --latency -s clients/loadtest/halfway.lua \
--       http://127.0.0.1:8080/v1/render -- my_scene.json [none]
--
-- The scene file is the first argument after `--` (or $HALFWAY_SCENE); a second argument
-- `none` sends it unchanged every time (the cache then answers all but the first). Request n of
-- thread t puts the first light's x at x (1 + 1e-12 (B + t 10^6 + n)) (1e-12 (...) when x is
-- 0), x being the first number after the first "position" that follows "lights" in the file and
-- B a block drawn at random (/dev/urandom) per invocation, one of 1000 multiples of 10^6, so
-- that a second invocation against the same daemon does not meet the first one's cached images
-- (unless both draw the same block), and so that the light moves by at most about 1e-3 x.
-- The last line is one JSON object: requests, statuses, cache, latency percentiles in ms.

local threads = {}
local thread_number = 0
local block = nil

local function random_block()
   local seed = os.time()
   local source = io.open("/dev/urandom", "rb")
   if source then
      local bytes = source:read(4)
      source:close()
      seed = 0
      for i = 1, #bytes do
         seed = seed * 256 + bytes:byte(i)
      end
   end
   math.randomseed(seed)
   return math.random(0, 999) * 1e6
end

function setup(thread)
   block = block or random_block()
   thread:set("id", thread_number)
   thread:set("first", block + thread_number * 1e6)
   thread_number = thread_number + 1
   table.insert(threads, thread)
end

local before, after, x, step
local vary = true
local sent = 0
statuses = {}
cache = {}

function init(args)
   local path = args[1] or os.getenv("HALFWAY_SCENE")
   if not path then
      error("halfway.lua: the scene file is the first argument after -- (or $HALFWAY_SCENE)")
   end
   local file = assert(io.open(path, "rb"), "halfway.lua: cannot read " .. path)
   local text = file:read("*a")
   file:close()
   vary = args[2] ~= "none"
   wrk.method = "POST"
   wrk.headers["Content-Type"] = "application/json"
   wrk.headers["Accept"] = "image/png"
   if not vary then
      wrk.body = text
      return
   end
   local lights = text:find('"lights"', 1, true)
   local _, open = text:find('"position"%s*:%s*%[%s*', lights or #text + 1)
   local number = open and text:match("^[-+]?[%d.]+[eE]?[-+]?%d*", open + 1)
   if not lights or not number then
      error("halfway.lua: " .. path .. " has no lights[0].position to vary (or pass `none`)")
   end
   before = text:sub(1, open)
   after = text:sub(open + 1 + #number)
   x = tonumber(number)
   step = 1e-12 * (x == 0 and 1 or math.abs(x))
   sent = first
end

function request()
   if not vary then
      return wrk.format()
   end
   sent = sent + 1
   return wrk.format(nil, nil, nil, before .. string.format("%.17g", x + step * sent) .. after)
end

function response(status, headers, body)
   local key = tostring(status)
   statuses[key] = (statuses[key] or 0) + 1
   local answered = headers["Halfway-Cache"] or headers["halfway-cache"] or "none"
   cache[answered] = (cache[answered] or 0) + 1
end

local function json_object(counts)
   local parts = {}
   for key, count in pairs(counts) do
      table.insert(parts, string.format('"%s": %d', key, count))
   end
   table.sort(parts)
   return "{" .. table.concat(parts, ", ") .. "}"
end

function done(summary, latency, requests)
   local all_statuses, all_cache = {}, {}
   for _, thread in ipairs(threads) do
      for key, count in pairs(thread:get("statuses") or {}) do
         all_statuses[key] = (all_statuses[key] or 0) + count
      end
      for key, count in pairs(thread:get("cache") or {}) do
         all_cache[key] = (all_cache[key] or 0) + count
      end
   end
   local errors = summary.errors
   io.write(string.format(
      '{"requests": %d, "seconds": %.3f, "throughput": %.3f, "statuses": %s, "cache": %s, ' ..
      '"p50_ms": %.3f, "p90_ms": %.3f, "p99_ms": %.3f, "max_ms": %.3f, ' ..
      '"socket_errors": {"connect": %d, "read": %d, "write": %d, "timeout": %d}}\n',
      summary.requests, summary.duration / 1e6, summary.requests / (summary.duration / 1e6),
      json_object(all_statuses), json_object(all_cache),
      latency:percentile(50) / 1000, latency:percentile(90) / 1000,
      latency:percentile(99) / 1000, latency.max / 1000,
      errors.connect, errors.read, errors.write, errors.timeout))
end
