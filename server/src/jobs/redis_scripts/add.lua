
if redis.call('EXISTS', job) == 1 then return {'taken'} end
local scene = ARGV[10]
local length = redis.call('XLEN', stream)
local bytes = tonumber(redis.call('GET', stream_bytes) or '0')
if length >= tonumber(ARGV[11]) or (length > 0 and bytes + #scene > tonumber(ARGV[12])) then
  return {'full', length, bytes}
end
local now = now_ms()
local deadline = now + tonumber(ARGV[8])
local entry = redis.call('XADD', stream, '*', 'id', id, 'scene', scene)
redis.call('HSET', job, 'status', 'queued', 'format', ARGV[6], 'etag', ARGV[7],
           'posted_ms', now, 'deadline_ms', deadline, 'poster', ARGV[9], 'entry', entry,
           'scene_bytes', #scene, 'deliveries', 0)
redis.call('PEXPIRE', job, deadline - now + retention)
redis.call('INCRBY', stream_bytes, #scene)
return {'queued', entry}
