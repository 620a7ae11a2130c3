-- Every request a different flight condition: the fixture with its vehicle mass changed
-- per request (multi_boost_6dof has no aero data, so dynamic pressure cannot vary), to the
-- path $MIXLOGIC_BENCH_PATH (default /v1/mixing, e.g. /v1/mixing?fields=matrix).
local path = os.getenv("MIXLOGIC_BENCH_REQUEST") or "fixtures/multi_boost_6dof.request.json"
local file = assert(io.open(path, "rb"))
local body = file:read("*a")
file:close()
local prefix, suffix = body:match('^(.-"mass":%s*)[%d%.eE+-]+(.*)$')
assert(prefix, "no vehicle mass in " .. path)

local threads = 0
function setup(thread)
  threads = threads + 1
  thread:set("id", threads)
end

local target = os.getenv("MIXLOGIC_BENCH_PATH") or "/v1/mixing"
local counter = 0
local headers = { ["Content-Type"] = "application/json" }
function request()
  counter = counter + 1
  -- Disjoint per thread: thread n uses masses n·1e9 + counter.
  local mass = id * 1e9 + counter
  return wrk.format("POST", target, headers, prefix .. string.format("%.1f", mass) .. suffix)
end
