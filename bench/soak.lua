-- The soak's request mix for wrk: valid fixtures with varied vehicle mass (each named
-- `soak-<n>`, so its answer says which request it answers) and faulty requests, from
-- $SOAK_DIR/requests.tsv; every answer is compared with the one the same request got alone
-- ($SOAK_DIR/expected.tsv, `"cached"` removed), written by bench/soak_prepare.py.
-- Batches (`batch`) go to /v1/mixing/batch?fields=matrix and are matched by their first
-- point's time, their summary's cache counts removed.
local dir = os.getenv("SOAK_DIR") or "target/soak"
local faulty_share = tonumber(os.getenv("SOAK_FAULTY_SHARE") or "0.25")
local batch_share = tonumber(os.getenv("SOAK_BATCH_SHARE") or "0.02")

local function lines(path)
  local file = assert(io.open(path, "rb"))
  local list = {}
  for line in file:lines() do
    local a, b, c = line:match("^([^\t]*)\t([^\t]*)\t(.*)$")
    list[#list + 1] = { a, b, c }
  end
  file:close()
  return list
end

local valid, faulty, batches = {}, {}, {}
for _, r in ipairs(lines(dir .. "/requests.tsv")) do
  local path = r[1] == "batch" and "/v1/mixing/batch?fields=matrix" or "/v1/mixing"
  local request = wrk.format("POST", path, { ["Content-Type"] = r[2] }, r[3])
  if r[1] == "valid" then
    valid[#valid + 1] = request
  elseif r[1] == "batch" then
    batches[#batches + 1] = request
  else
    faulty[#faulty + 1] = request
  end
end
local by_name, refusals = {}, {}
for _, e in ipairs(lines(dir .. "/expected.tsv")) do
  if e[1] == "-" then refusals[e[2] .. "\t" .. e[3]] = true else by_name[e[1]] = e[3] end
end

local threads = {}
function setup(thread)
  thread:set("id", #threads + 1)
  threads[#threads + 1] = thread
end

function init(args)
  math.randomseed(id * 7919)
  ok, matched, mismatched, refused, unexpected, s5xx = 0, 0, 0, 0, 0, 0
  statuses = {}
end

function request()
  local draw = math.random()
  if draw < batch_share then
    return batches[math.random(#batches)]
  elseif draw < batch_share + faulty_share then
    return faulty[math.random(#faulty)]
  end
  return valid[math.random(#valid)]
end

function response(status, headers, body)
  statuses[status] = (statuses[status] or 0) + 1
  if status >= 500 then s5xx = s5xx + 1 end
  if status == 200 then
    local name = body:match('^{"name":"(soak%-%d+)"')
    local answer = body:gsub('"cached":%a+', "", 1)
    if not name then
      local first = body:match('^{"results":%[{"t":([%d%.eE+-]+)')
      name = first and ("batch-" .. first)
      answer = body:gsub('"cache_hits":%d+,"cache_misses":%d+', "", 1)
    end
    local expected = name and by_name[name]
    if expected and answer == expected then
      matched = matched + 1
    else
      mismatched = mismatched + 1
    end
  elseif refusals[status .. "\t" .. body] then
    refused = refused + 1
  else
    unexpected = unexpected + 1
  end
end

function done(summary, latency, requests)
  local total = { matched = 0, mismatched = 0, refused = 0, unexpected = 0, s5xx = 0 }
  local codes = {}
  for _, thread in ipairs(threads) do
    for key in pairs(total) do total[key] = total[key] + thread:get(key) end
    for code, count in pairs(thread:get("statuses")) do
      codes[code] = (codes[code] or 0) + count
    end
  end
  local list = {}
  for code, count in pairs(codes) do list[#list + 1] = code .. ":" .. count end
  table.sort(list)
  local e = summary.errors
  io.write(string.format("SOAK requests=%d seconds=%.1f rps=%.0f\n", summary.requests,
    summary.duration / 1e6, summary.requests / (summary.duration / 1e6)))
  io.write("SOAK statuses " .. table.concat(list, " ") .. "\n")
  io.write(string.format("SOAK socket_errors connect=%d read=%d write=%d timeout=%d status_non2xx3xx=%d\n",
    e.connect, e.read, e.write, e.timeout, e.status))
  io.write(string.format("SOAK valid_matched=%d valid_mismatched=%d refusals_matched=%d refusals_unexpected=%d 5xx=%d\n",
    total.matched, total.mismatched, total.refused, total.unexpected, total.s5xx))
  io.write(string.format("SOAK latency_p50_ms=%.2f p99_ms=%.2f max_ms=%.2f\n",
    latency:percentile(50) / 1000, latency:percentile(99) / 1000, latency.max / 1000))
end
