#!/usr/bin/env bash
# `cleftplate serve` as a process: its address line, the token on other interfaces than
# 127.0.0.1, the upload size limit, a port in use, a clean stop on SIGTERM.
set -u
cleftplate=$1
here=$(dirname "$0")
source "$here/common.sh"
source "$here/serve_common.sh"
http() { curl -s -o "$work/body" -w '%{http_code}' "$@"; }

start_server "$work/local.log" --data-dir "$work/data" --max-upload-mb 1
expect "it listens on 127.0.0.1 by default" '[[ "$url" == http://127.0.0.1:* ]]'
expect "no token is asked on 127.0.0.1" '[ "$(http "${url}api/health")" = 200 ] && grep -q "\"status\":\"ok\"" "$work/body"'
expect "a case is created" \
  '[ "$(http -X POST "${url}api/cases" -d "{\"pseudonym\":\"S-1\"}")" = 201 ]'
head -c 1500000 /dev/zero >"$work/big.stl"
expect "an upload over --max-upload-mb gets 413 with a message" \
  '[ "$(http -F "scan=@$work/big.stl" "${url}api/cases/1/scans")" = 413 ] && grep -q "larger than" "$work/body"'
expect "the server still answers after it" '[ "$(http "${url}api/cases")" = 200 ] && grep -q "S-1" "$work/body"'
expect "a path out of the front end's folder is not served" \
  '[ "$(http --path-as-is "${url}../../../../etc/passwd")" = 404 ] && [ "$(http --path-as-is "${url}api/../../etc/passwd")" = 404 ]'
port=${url#http://127.0.0.1:}
port=${port%/}
"$cleftplate" serve --port "$port" --data-dir "$work/data2" >/dev/null 2>"$work/inuse.err"; status=$?
expect "a port in use is refused with exit 1 and an error line" '[ $status -eq 1 ] && grep -q "^error: cannot listen" "$work/inuse.err"'
stop_server
expect "SIGTERM stops the server with exit 0" '[ $server_status -eq 0 ]'

start_server "$work/open.log" --host 0.0.0.0 --data-dir "$work/data"
token=$(sed -n 's/^token: \([0-9a-f]*\).*/\1/p' "$work/open.log")
expect "on another interface a token is generated and printed" '[ ${#token} -eq 32 ]'
open=${url/0.0.0.0/127.0.0.1}
expect "without the token the API answers 401" '[ "$(http "${open}api/cases")" = 401 ]'
expect "a wrong token is refused" '[ "$(http -H "Authorization: Bearer nottheone" "${open}api/cases")" = 401 ]'
expect "with the token as a header the API answers" \
  '[ "$(http -H "Authorization: Bearer $token" "${open}api/cases")" = 200 ] && grep -q "S-1" "$work/body"'
expect "with the token in the query too" '[ "$(http "${open}api/cases?token=$token")" = 200 ]'
stop_server

"$cleftplate" serve --port 0 --data-dir /proc/nowhere >/dev/null 2>"$work/dir.err"; status=$?
expect "an unusable data directory is refused with exit 1" '[ $status -eq 1 ] && grep -q "^error: cannot use the data directory" "$work/dir.err"'
finish
