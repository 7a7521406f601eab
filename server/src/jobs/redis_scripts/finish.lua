
drop_entry(ARGV[6], ARGV[7])
local status = redis.call('HGET', job, 'status')
if not status then return 'gone' end
if not live(status) then return 'lost' end
local fields = {}
for i = 8, #ARGV do fields[#fields + 1] = ARGV[i] end
end_job(now_ms(), fields)
return 'stored'
