-- The same request every time: after the first, every request is a cache hit.
local path = os.getenv("MIXLOGIC_BENCH_REQUEST") or "fixtures/multi_boost_6dof.request.json"
local file = assert(io.open(path, "rb"))
wrk.method = "POST"
wrk.body = file:read("*a")
wrk.headers["Content-Type"] = "application/json"
file:close()
