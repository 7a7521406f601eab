
local record = redis.call('HMGET', job, 'status', 'entry', 'scene_bytes')
if not record[1] then return 0 end
if live(record[1]) then
  end_job(now_ms(), {'status', 'cancelled'})
  drop_entry(record[2], record[3])
  return 1
end
redis.call('DEL', job)
forget_result(id)
return 2
