
local job, stream, stream_bytes = KEYS[1], KEYS[2], KEYS[3]
local results, results_bytes, charges = KEYS[4], KEYS[5], KEYS[6]
local id, group = ARGV[1], ARGV[2]
local retention, bound, job_prefix = tonumber(ARGV[3]), tonumber(ARGV[4]), ARGV[5]
local function now_ms()
  local t = redis.call('TIME')
  return tonumber(t[1]) * 1000 + math.floor(tonumber(t[2]) / 1000)
end
local function live(status) return status == 'queued' or status == 'running' end
-- The job's stream entry is acknowledged and deleted: it no longer counts against the bounds.
local function drop_entry(entry, scene_bytes)
  if not entry or entry == '' then return end
  redis.call('XACK', stream, group, entry)
  if redis.call('XDEL', stream, entry) == 1 then
    if redis.call('DECRBY', stream_bytes, tonumber(scene_bytes) or 0) < 0 then
      redis.call('SET', stream_bytes, 0)
    end
  end
end
local function forget_result(other)
  local charge = tonumber(redis.call('HGET', charges, other) or '0')
  redis.call('HDEL', charges, other)
  redis.call('ZREM', results, other)
  if charge > 0 then redis.call('DECRBY', results_bytes, charge) end
end
-- A live job ends: its fields, its retention from now, its charge against the byte bound; past
-- the bound the earliest ended results go (never this one).
local function end_job(now, fields)
  redis.call('HSET', job, unpack(fields))
  local charged = 512 + redis.call('HSTRLEN', job, 'image') + redis.call('HSTRLEN', job, 'detail')
  redis.call('HSET', job, 'charged', charged, 'ended_ms', now)
  redis.call('PEXPIRE', job, retention)
  for _, old in ipairs(redis.call('ZRANGEBYSCORE', results, '-inf', now - retention,
                                  'LIMIT', 0, 256)) do
    forget_result(old)
  end
  redis.call('ZADD', results, now, id)
  redis.call('HSET', charges, id, charged)
  local total = redis.call('INCRBY', results_bytes, charged)
  while total > bound do
    local oldest = redis.call('ZRANGE', results, 0, 0)[1]
    if not oldest or oldest == id then break end
    redis.call('DEL', job_prefix .. oldest)
    forget_result(oldest)
    total = tonumber(redis.call('GET', results_bytes) or '0')
  end
end
local deadline_fields = {'status', 'deadline_exceeded', 'error', 'deadline_exceeded',
                         'detail', 'the job did not finish within its deadline'}
