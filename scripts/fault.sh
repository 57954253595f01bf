#!/usr/bin/env bash
# Fault-and-load probes of the real `hydrotune serve` (issue #17). Rerunnable:
# every probe uses a fresh temporary data directory and its own server, and
# prints one line of figures. Needs python3 and curl.
#
#   scripts/fault.sh                 # all probes, release build
#   ROUNDS=20 LOG_MB=100 scripts/fault.sh
#   BIN=target/debug/hydrotune scripts/fault.sh
#
# Probes: kill -9 rounds during PATCHes (acknowledged changes lost),
# idle-connection flood (connections still held after the idle timeout),
# abandoned heavy runs (server CPU after the clients left), large-log read
# (RSS peak while paging a LOG_MB log), shutdown with half-open
# connections (SIGTERM → exit time).
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${ROUNDS:-10}
LOG_MB=${LOG_MB:-100}
FLOOD=${FLOOD:-300}
export CARGO_INCREMENTAL=0
# BIN=target/debug/hydrotune uses an existing build (sim-core is optimised
# in dev builds too); otherwise a release build is made.
if [ -z "${BIN:-}" ]; then
  nice -n 10 cargo build -q --release -p server --bin hydrotune
  BIN=target/release/hydrotune
fi
exec python3 - "$BIN" "$ROUNDS" "$LOG_MB" "$FLOOD" <<'PY'
import json, os, shutil, signal, socket, sqlite3, subprocess, sys, tempfile, threading, time
import urllib.request

BIN, ROUNDS, LOG_MB, FLOOD = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])

def start(data, *extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith("HYDROTUNE_")}
    env["HYDROTUNE_LOG"] = "error"
    p = subprocess.Popen([BIN, "serve", "--port", "0", "--data-dir", data, *extra],
                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env, text=True)
    url = p.stdout.readline().split()[-1].rstrip("/")
    return p, url, url.split("//")[1]

def req(method, url, body=None, timeout=30):
    data = None if body is None else json.dumps(body).encode()
    r = urllib.request.Request(url, data=data, method=method,
                               headers={"content-type": "application/json"})
    with urllib.request.urlopen(r, timeout=timeout) as resp:
        return resp.status, resp.read(), resp.headers

def rss_kib(pid):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0

def cpu_ticks(pid):
    f = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return int(f[11]) + int(f[12])

def preset(url):
    return json.loads(req("GET", url + "/api/v1/presets/axis2_tc1_msta")[1])

def new_session(url, scenario):
    st, body, _ = req("POST", url + "/api/v1/sessions", {"name": "probe", "scenario": scenario})
    return json.loads(body)["id"]

def stop(p):
    if p.poll() is None:
        p.kill()
        p.wait()

def probe_kill9():
    d = tempfile.mkdtemp()
    acked, lost, disorder = 0, 0, 0
    p, url, _ = start(d)
    sid = new_session(url, preset(url))
    stop(p)
    for r in range(ROUNDS):
        p, url, _ = start(d)
        done = threading.Event()
        last = [None]
        def patch():
            i = 0
            while not done.is_set():
                try:
                    st, body, _ = req("PATCH", f"{url}/api/v1/sessions/{sid}", {"name": f"n{r}-{i}"}, timeout=5)
                    last[0] = json.loads(body)["revision"]
                    i += 1
                except Exception:
                    return
        t = threading.Thread(target=patch); t.start()
        time.sleep(0.3)
        p.send_signal(signal.SIGKILL); p.wait(); done.set(); t.join()
        p, url, _ = start(d)
        rev = json.loads(req("GET", f"{url}/api/v1/sessions/{sid}")[1])["revision"]
        if last[0] is not None:
            acked = last[0]
            lost += max(0, last[0] - rev)
        stop(p)
    shutil.rmtree(d)
    print(f"kill9: rounds={ROUNDS} last_acked_revision={acked} acknowledged_lost={lost}")

def probe_idle_flood():
    d = tempfile.mkdtemp()
    p, url, addr = start(d, "--idle-connection-timeout-s", "2", "--header-read-timeout-s", "2")
    host, port = addr.split(":")
    socks = []
    for _ in range(FLOOD):
        try:
            socks.append(socket.create_connection((host, int(port)), timeout=5))
        except OSError:
            break
    time.sleep(4)
    held = 0
    for s in socks:
        s.setblocking(False)
        try:
            held += 0 if s.recv(1) == b"" else 1
        except BlockingIOError:
            held += 1
        except OSError:
            pass
        s.close()
    t0 = time.time(); st = req("GET", url + "/healthz", timeout=10)[0]
    print(f"idle_flood: opened={len(socks)} still_held_after_4s={held} (idle timeout 2 s) healthz={st} in {1000*(time.time()-t0):.0f} ms")
    stop(p); shutil.rmtree(d)

def probe_abandoned():
    d = tempfile.mkdtemp()
    p, url, _ = start(d, "--max-sim-steps", "1000000000")
    sc = preset(url); sc["sim"]["control_period_s"] = 1e-5; sc["sim"]["duration_s"] = 600.0
    body = json.dumps(sc)
    procs = [subprocess.Popen(["curl", "-s", "-m", "1", "-o", "/dev/null", "-H", "content-type: application/json",
                               "-d", body, url + "/api/v1/simulate?trace=false"]) for _ in range(2)]
    for c in procs: c.wait()
    busy0 = cpu_ticks(p.pid); time.sleep(1.0); busy_during = cpu_ticks(p.pid) - busy0
    hz = os.sysconf("SC_CLK_TCK")
    st = None
    try:
        st = req("POST", url + "/api/v1/simulate?trace=false", preset(url), timeout=30)[0]
    except Exception as e:
        st = getattr(e, "code", str(e))
    print(f"abandoned_runs: 2 heavy runs (6e7 steps each) abandoned after 1 s; server CPU in the next second = {100*busy_during/hz:.0f}% of one core; next simulate = {st}")
    stop(p); shutil.rmtree(d)

def probe_large_log():
    d = tempfile.mkdtemp()
    p, url, _ = start(d)
    sid = new_session(url, preset(url))
    stop(p)
    db = sqlite3.connect(os.path.join(d, "hydrotune.sqlite3"))
    pad = "x" * 500_000
    seq = db.execute("SELECT MAX(seq) FROM log WHERE session_id=?", (sid,)).fetchone()[0]
    for i in range(LOG_MB * 2):
        seq += 1
        db.execute("INSERT INTO log VALUES (?,?,?,?,?,?)",
                   (sid, seq, 0, "scenario", 1, json.dumps({"source": "probe", "pad": pad})))
    db.commit(); db.close()
    p, url, _ = start(d)
    rss0 = rss_kib(p.pid); peak = [rss0]; done = threading.Event()
    def sample():
        while not done.is_set():
            peak[0] = max(peak[0], rss_kib(p.pid)); time.sleep(0.01)
    t = threading.Thread(target=sample); t.start()
    after, pages, total, t0 = 0, 0, 0, time.time()
    while True:
        st, body, headers = req("GET", f"{url}/api/v1/sessions/{sid}/log?limit=1000&after={after}", timeout=60)
        pages += 1; total += len(body)
        nxt = headers.get("x-hydrotune-next-after")
        if nxt is None: break
        after = int(nxt)
    done.set(); t.join()
    print(f"large_log: {LOG_MB} MB log read in {pages} pages ({total/1e6:.0f} MB) in {time.time()-t0:.1f} s; server RSS {rss0/1024:.1f} MiB -> peak {peak[0]/1024:.1f} MiB")
    stop(p); shutil.rmtree(d)

def probe_shutdown():
    d = tempfile.mkdtemp()
    p, url, addr = start(d, "--shutdown-timeout-s", "2")
    host, port = addr.split(":")
    socks = []
    for i in range(50):
        s = socket.create_connection((host, int(port)))
        if i % 2:
            s.sendall(b"GET /api/v1/sessions HTTP/1.1\r\nHost: " + addr.encode() + b"\r\nX-Half: ")
        else:
            s.sendall(b"POST /api/v1/sessions HTTP/1.1\r\nHost: " + addr.encode() +
                      b"\r\nContent-Type: application/json\r\nContent-Length: 999\r\n\r\n{\"na")
        socks.append(s)
    time.sleep(0.3)
    t0 = time.time(); p.send_signal(signal.SIGTERM)
    try:
        code = p.wait(timeout=60); took = time.time() - t0
        print(f"shutdown: 50 half-sent requests; SIGTERM -> exit {code} in {took:.2f} s (deadline 2 s)")
    except subprocess.TimeoutExpired:
        print("shutdown: 50 half-sent requests; still running 60 s after SIGTERM")
        stop(p)
    for s in socks: s.close()
    shutil.rmtree(d)

for probe in (probe_kill9, probe_idle_flood, probe_abandoned, probe_large_log, probe_shutdown):
    try:
        probe()
    except Exception as e:
        print(f"{probe.__name__}: FAILED {e!r}")
PY
