#!/usr/bin/env bash
# End-to-end checks of issue 12's protocol parts: the setup record, --dry-run, llm.budget_usd and
# the cassette as a cache, against a fake OpenAI server (python3) that counts its requests.
set -u
AONAV="$1"
SOURCE="$2"  # the source tree (for the shipped prompts and presets)
WORK="$(mktemp -d)"
SERVER_PID=""
trap '[ -n "$SERVER_PID" ] && kill "$SERVER_PID" 2>/dev/null; rm -rf "$WORK"' EXIT
fail=0
check() {  # check DESCRIPTION PYTHON-EXPRESSION-OVER-d (d = the JSON in $WORK/out)
  if python3 -c "import json,sys; d=json.load(open('$WORK/out')); sys.exit(0 if ($2) else 1)"; then
    echo "ok: $1"
  else
    echo "FAIL: $1"; head -c 3000 "$WORK/out"; echo; cat "$WORK/err" | tail -5; fail=1
  fi
}
# The fake model: every PathAgent answer is Stop, every answer bills 1024 output tokens.
cat >"$WORK/server.py" <<'PY'
import http.server, json, sys
count_file = sys.argv[1]
class H(http.server.BaseHTTPRequestHandler):
    def do_POST(self):
        self.rfile.read(int(self.headers.get("Content-Length", 0)))
        with open(count_file, "a") as f: f.write("x\n")
        body = json.dumps({"choices": [{"message": {"role": "assistant", "content":
            json.dumps({"Thought": "t", "New Planning": "p", "Action": "Stop"})}}],
            "usage": {"prompt_tokens": 0, "completion_tokens": 1024}}).encode()
        self.send_response(200); self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body))); self.end_headers(); self.wfile.write(body)
    def log_message(self, *a): pass
s = http.server.HTTPServer(("127.0.0.1", 0), H)
open(count_file + ".port", "w").write(str(s.server_address[1]))
s.serve_forever()
PY
: >"$WORK/requests"
python3 "$WORK/server.py" "$WORK/requests" &
SERVER_PID=$!
for _ in $(seq 100); do [ -s "$WORK/requests.port" ] && break; sleep 0.05; done
PORT="$(cat "$WORK/requests.port")"
requests() { wc -l <"$WORK/requests" | tr -d ' '; }
# 1024 output tokens at 976.5625 USD per million (= 1e6 / 1024) cost exactly 1 USD per call.
cat >"$WORK/fake.yaml" <<YAML
llm:
  high: {provider: openai, base_url: "http://127.0.0.1:$PORT/v1", model: fake, api_key_env: AONAV_FAKE_KEY}
  prices:
    fake: {input_per_mtok: 0.0, output_per_mtok: 976.5625}
executive:
  max_decisions: 3
safety:
  mode: "off"
sim:
  view_size: 96
YAML
export AONAV_FAKE_KEY=not-a-key

# --dry-run: hand-computed calls (2 episodes x 3 decisions x 1 PathAgent call; the low level is the
# heuristic) and output tokens (6 x max_tokens 1024); nothing written, nothing sent.
"$AONAV" run --config "$WORK/fake.yaml" --set run.episodes=2 --dry-run --out "$WORK/dry" >"$WORK/out" 2>"$WORK/err"
echo "rc $?" >>"$WORK/err"
check "run --dry-run estimates 6 calls and 6144 output tokens" \
  "d['calls_max'] == 6 and d['output_tokens_max'] == 6144 and d['arms']['off']['low']['calls'] == 0 and abs(d['cost_usd_max'] - 6.0) < 1e-9"
[ ! -e "$WORK/dry" ] && [ "$(requests)" = 0 ] && echo "ok: --dry-run wrote and sent nothing" || { echo "FAIL: --dry-run wrote or sent"; fail=1; }
"$AONAV" compare --config "$WORK/fake.yaml" --set run.episodes=2 --arms off,repair --dry-run --out "$WORK/dry" >"$WORK/out" 2>"$WORK/err"
code=$?
[ "$code" = 0 ] && [ ! -s "$WORK/err" ] && echo "ok: compare --dry-run exits 0 with nothing on stderr" \
  || { echo "FAIL: compare --dry-run exit $code"; cat "$WORK/err"; fail=1; }
check "compare --dry-run counts every arm" "d['calls_max'] == 12 and sorted(d['arms']) == ['off', 'repair']"

# Budget 3 USD, 5 episodes of one 1-USD call each (Stop at the first decision): the first episode's
# upper bound is 3 decisions = 3 USD (admitted), then each expected at the 1 USD mean: episodes 1-3
# run (spent 3), the 4th would pass the cap.
"$AONAV" run --config "$WORK/fake.yaml" --set run.episodes=5 --set llm.budget_usd=3 --out "$WORK/b" >"$WORK/out" 2>"$WORK/err"
echo "rc $?" >>"$WORK/err"
check "the budget stops the run after 3 paid episodes, exit 0" \
  "d['stopped'] == 'budget' and abs(d['budget']['spent_usd'] - 3.0) < 1e-9 and d['summary']['off']['episodes'] == 3 and d['episodes_not_run'] == 2"
[ "$(wc -l <"$WORK/b/results.jsonl" | tr -d ' ')" = 3 ] && [ "$(requests)" = 3 ] && echo "ok: 3 rows kept, 3 requests" \
  || { echo "FAIL: rows $(wc -l <"$WORK/b/results.jsonl"), requests $(requests)"; fail=1; }
grep -q 'llm.budget_usd' "$WORK/err" && echo "ok: the stop is said on stderr" || { echo "FAIL: no budget line on stderr"; fail=1; }
"$AONAV" run --config "$WORK/fake.yaml" --set run.episodes=5 --out "$WORK/b" >"$WORK/out" 2>"$WORK/err"
check "a rerun without the cap continues with the 2 missing episodes" \
  "d['stopped'] == 'none' and d['summary']['off']['episodes'] == 5 and abs(d['budget']['spent_usd'] - 2.0) < 1e-9 and d['episodes_not_run'] == 0"

# The cassette as a cache (run keeps one by default with a model): a rerun of finished decisions
# (rows deleted) makes no request.
"$AONAV" run --config "$WORK/fake.yaml" --set run.episodes=2 --out "$WORK/c" >"$WORK/out" 2>"$WORK/err"
before="$(requests)"
[ "$before" = 7 ] && [ -s "$WORK/c/cassette.jsonl" ] && echo "ok: the first run asked the model (2 calls), kept in DIR/cassette.jsonl" || { echo "FAIL: $before requests so far, expected 7"; fail=1; }
rm "$WORK/c/results.jsonl"
"$AONAV" run --config "$WORK/fake.yaml" --set run.episodes=2 --out "$WORK/c" >"$WORK/out" 2>"$WORK/err"
[ "$(requests)" = "$before" ] && echo "ok: the rerun made no request (cassette)" \
  || { echo "FAIL: the rerun made $(( $(requests) - before )) request(s)"; fail=1; }
check "replayed answers cost nothing" "d['summary']['off']['episodes'] == 2 and d['budget']['spent_usd'] == 0"

# The setup record: prompt hashes equal sha256sum of the shipped files; the episode file's hash.
check "run records the setup" "d['setup']['arms']['off']['proposers']['high'] == {'provider': 'openai', 'model': 'fake', 'base_url': 'http://127.0.0.1:$PORT/v1', 'temperature': 0.0, 'max_tokens': 1024} and d['setup']['aonav_version'] != ''"
for key_file in high_system:high_level_system high_user:high_level_user high_candidate:high_level_candidate low_system:low_level_system; do
  key="${key_file%%:*}"; file="$SOURCE/config/prompts/${key_file#*:}.txt"
  want="$(sha256sum "$file" | cut -d' ' -f1)"
  check "setup: $key SHA-256 is sha256sum of $file" "d['setup']['arms']['off']['prompts']['$key'] == {'source': 'builtin', 'sha256': '$want', 'bytes': $(wc -c <"$file")}"
done
want="$(sha256sum "$WORK/c/episodes.json.gz" | cut -d' ' -f1)"
check "setup: the episode file and its SHA-256" "d['setup']['episodes'] == {'file': '$WORK/c/episodes.json.gz', 'sha256': '$want', 'count': 2, 'generated': True}"
want="$(head -c -1 "$WORK/c/config.yaml" | sha256sum | cut -d' ' -f1)"  # config.yaml is the effective YAML + newline
check "setup: the config hash is that of the effective YAML" "d['setup']['arms']['off']['config_sha256'] == '$want'"

# compare: summary.json and summary.md record every arm's setup; by default the arms' prompts match.
"$AONAV" compare --config "$WORK/fake.yaml" --set run.episodes=1 --arms off,repair --out "$WORK/cmp" >/dev/null 2>"$WORK/err"
cp "$WORK/cmp/summary.json" "$WORK/out"
check "compare's summary.json records both arms with the same prompts" \
  "sorted(d['setup']['arms']) == ['off', 'repair'] and d['setup']['arms']['off']['prompts'] == d['setup']['arms']['repair']['prompts'] and d['stopped'] == 'none'"
grep -q '^## Setup' "$WORK/cmp/summary.md" && grep -q 'high_candidate' "$WORK/cmp/summary.md" \
  && echo "ok: summary.md has the setup section" || { echo "FAIL: summary.md lacks the setup"; fail=1; }

# Fail closed: a negative budget or a missing candidate-line file is exit 2 naming the key.
for bad in "llm.budget_usd=-1" "llm.budget_usd=.nan" "llm.prompts.high_candidate=$WORK/none.txt"; do
  "$AONAV" run --set "$bad" --dry-run --out "$WORK/bad" >/dev/null 2>"$WORK/err"
  rc=$?
  [ "$rc" = 2 ] && grep -q "${bad%%=*}" "$WORK/err" && echo "ok: --set $bad refused naming the key" \
    || { echo "FAIL: --set $bad: exit $rc"; cat "$WORK/err"; fail=1; }
done

# The ao-planner preset loads and validates; its dry run: 100 episodes x 5 decisions x (4 + 1) calls,
# each at max_tokens 1024 output tokens (no API key needed to estimate).
PRESET="$SOURCE/config/presets/ao-planner.yaml"
"$AONAV" config --config "$PRESET" --print >"$WORK/preset.yaml" 2>"$WORK/err" && grep -q 'max_decisions: 5' "$WORK/preset.yaml" \
  && grep -q 'view_size: 512' "$WORK/preset.yaml" && echo "ok: the ao-planner preset loads" || { echo "FAIL: preset"; cat "$WORK/err"; fail=1; }
env -u GEMINI_API_KEY -u OPENAI_API_KEY "$AONAV" run --config "$PRESET" --set run.episodes=100 --dry-run >"$WORK/out" 2>"$WORK/err"
check "the preset's dry run: 2500 calls, 2560000 output tokens at most" \
  "d['calls_max'] == 2500 and d['output_tokens_max'] == 2560000 and d['arms']['off']['low']['model'] == 'gemini-1.5-pro' and d['arms']['off']['high']['model'] == 'gpt-4o'"
exit $fail
