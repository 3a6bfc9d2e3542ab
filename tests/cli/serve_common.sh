# Shared by the server's tests: `start_server LOG ARGS…` starts `cleftplate serve --port 0 ARGS…`
# in the background and sets $server_pid and $url once it listens; `stop_server` ends it with
# SIGTERM and sets $server_status.
start_server() {
  local log=$1
  shift
  "$cleftplate" serve --port 0 "$@" >"$log" 2>"$log.err" &
  server_pid=$!
  url=""
  for _ in $(seq 150); do
    url=$(grep -o 'http://[0-9.]*:[0-9]*/' "$log" | head -1)
    [ -n "$url" ] && return 0
    kill -0 "$server_pid" 2>/dev/null || return 1
    sleep 0.1
  done
  return 1
}
stop_server() {
  kill -TERM "$server_pid" 2>/dev/null
  wait "$server_pid"
  server_status=$?
}
