
local claim = {'XCLAIM', stream, group, ARGV[6], 0}
for i = 7, #ARGV, 2 do claim[#claim + 1] = ARGV[i + 1] end
claim[#claim + 1] = 'JUSTID'
redis.call(unpack(claim))
local statuses = {}
for i = 7, #ARGV, 2 do
  statuses[#statuses + 1] = redis.call('HGET', job_prefix .. ARGV[i], 'status') or 'gone'
end
return statuses
