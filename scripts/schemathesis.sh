#!/usr/bin/env bash
# Property-based API test (issue #16): start the real server on a free
# loopback port with a temporary data directory, seed one session from
# examples/axis2_tc1_msta.json (so the session operations reach their logic,
# not only 404), run schemathesis with every check against the served
# OpenAPI document, stop the server. Exits non-zero on any failure.
#
# Usage: scripts/schemathesis.sh [path/to/hydrotune] [extra schemathesis args]
# Needs: schemathesis (pip install schemathesis), curl, python3.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/debug/hydrotune}
shift || true
[ -x "$bin" ] || cargo build -q -p server --bin hydrotune
data=$(mktemp -d)
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$bin" serve --port "$port" --data-dir "$data" --max-batch 1 >"$data/server.log" 2>&1 &
pid=$!
cleanup() { kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$data"; }
trap cleanup EXIT
base="http://127.0.0.1:$port"
for _ in $(seq 100); do curl -sf "$base/healthz" >/dev/null && break; sleep 0.1; done
body=$(python3 -c 'import json,sys; print(json.dumps({"name": "schemathesis", "scenario": json.load(open(sys.argv[1]))}))' examples/axis2_tc1_msta.json)
HYDROTUNE_SESSION_ID=$(curl -sf -H 'Content-Type: application/json' -d "$body" "$base/api/v1/sessions" |
  python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
export HYDROTUNE_SESSION_ID
schemathesis --config-file scripts/schemathesis.toml run "$base/api/v1/openapi.json" \
  --checks all --workers 1 --seed 16 --generation-database none --no-color \
  --request-timeout 30 "$@"
