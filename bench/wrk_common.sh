# Sourced by the wrk-driven scripts of bench/: what they share.

# Installs wrk (Debian package) when it is missing.
ensure_wrk() {
    if ! command -v wrk >/dev/null; then
        echo "== installing wrk" >&2
        apt-get update -qq && apt-get install -y -qq wrk >/dev/null
    fi
}

# Sets `script` (the wrk Lua script) and `path` (the request path) of a load KIND:
# `miss` (every request a new flight condition), `miss-fields` (the same with
# `?fields=matrix`) or `hit` (one request again and again).
wrk_kind() {
    case "$1" in
        miss) script=bench/http_bench_miss.lua path=/v1/mixing ;;
        miss-fields) script=bench/http_bench_miss.lua path="/v1/mixing?fields=matrix" ;;
        hit) script=bench/http_bench_hit.lua path=/v1/mixing ;;
        *) echo "unknown kind $1" >&2; exit 2 ;;
    esac
}
