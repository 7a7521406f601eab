
local entry = ARGV[6]
local record = redis.call('HMGET', job, 'status', 'deadline_ms', 'posted_ms', 'format', 'holder')
if not record[1] then drop_entry(entry, ARGV[9]); return {'gone'} end
if not live(record[1]) then drop_entry(entry, ARGV[9]); return {'ended'} end
local now = now_ms()
if now >= tonumber(record[2]) then
  end_job(now, deadline_fields)
  drop_entry(entry, ARGV[9])
  return {'ended'}
end
local deliveries = redis.call('HINCRBY', job, 'deliveries', 1)
if deliveries > tonumber(ARGV[8]) then
  end_job(now, {'status', 'failed', 'error', 'render_failed', 'detail',
    'the job was handed to a renderer ' .. (deliveries - 1) ..
    ' times (--max-deliveries) and none finished it: each replica stopped (died or stalled) ' ..
    'while it held the job, the last one ' .. (record[5] or '(none)')})
  drop_entry(entry, ARGV[9])
  return {'exhausted', deliveries - 1}
end
redis.call('HSET', job, 'status', 'running', 'holder', ARGV[7])
return {'render', deliveries, now, record[3], record[2], record[4], record[5] or ''}
