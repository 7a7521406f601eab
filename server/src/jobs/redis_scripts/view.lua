
local record = redis.call('HMGET', job, 'status', 'deadline_ms', 'entry', 'scene_bytes')
if not record[1] then return false end
local decided = 0
if live(record[1]) then
  local now = now_ms()
  if now >= tonumber(record[2]) then
    end_job(now, deadline_fields)
    drop_entry(record[3], record[4])
    decided = 1
  end
end
return {decided, redis.call('HMGET', job, unpack(ARGV, 6))}
