#!/usr/bin/env bash
# The scheduler's side on a real Slurm cluster (docs/farm.md): starts munged, slurmctld and slurmd as a
# single-node cluster on localhost, everything under one temporary folder, and renders a 48-frame 64x64
# sequence through tools/farm/submit.sh and tools/farm/chunk.sbatch as 4 chunks of 12:
#   A  alpha 0.1, the default pre-roll (44): every chunk reaches frame 0, so every frame is the unbroken
#      run's bytes;
#   B  alpha 0.25, the default pre-roll (17), through a stand-in renderer whose chunk 2 stops after 6
#      frames with exit 75 the first time: the driver resubmits it, it resumes, and chunk 2 is the same
#      bytes as that chunk rendered in one go (tools/farm/chunk.sbatch as a Kubernetes pod would run it,
#      JOB_COMPLETION_INDEX=2); every frame within the bound of tests/farm/check_farm.py, no seam steps;
#   C  as B with --preroll 0: the bound is broken and the seams are seen;
#   D  a bad flag: every chunk exits 2, the driver resubmits none and exits 2.
# The cluster is stopped and the folder removed on any exit; the daemons' and the chunks' logs are
# printed when the test fails.
#
# Usage: tests/farm/run_farm_test.sh AFTERGLOW_BIN
# Exit: 0 pass, 1 fail, 77 skip: Slurm or munge is not installed (tools/install-deps.sh --with-farm) or
# the daemons do not come up. With AFTERGLOW_TEST_REQUIRE_FARM=1 (CI) a skip is a failure.
set -uo pipefail

root=$(cd "$(dirname "$0")/../.." && pwd)
bin=$(realpath "${1:?usage: run_farm_test.sh AFTERGLOW_BIN}")
export PATH="$PATH:/usr/sbin:/sbin"
started=$(date +%s)

skip() {
  if [[ "${AFTERGLOW_TEST_REQUIRE_FARM:-0}" == 1 ]]; then
    echo "FAIL (AFTERGLOW_TEST_REQUIRE_FARM=1, so no skip): $*"
    exit 1
  fi
  echo "SKIP: $*"
  exit 77
}

for tool in munged mungekey munge unmunge slurmctld slurmd sbatch squeue sinfo scancel; do
  command -v "$tool" >/dev/null || skip "$tool not found: Slurm and munge are not installed (tools/install-deps.sh --with-farm)"
done
[[ -x "$bin" ]] || { echo "FAIL: $bin is not an executable"; exit 1; }

tmp=$(mktemp -d "${TMPDIR:-/tmp}/afterglow-farm.XXXXXX")
chmod 755 "$tmp"  # the munge socket's folder must be reachable by every user
mkdir -p "$tmp/munge-key" "$tmp/munge" "$tmp/state" "$tmp/spool" "$tmp/logs"
chmod 700 "$tmp/munge-key"
export SLURM_CONF=$tmp/slurm.conf
pids=()      # the daemons, in start order
drivers=()   # the background drivers
passed=0

print_logs() {
  local f d files=()
  # A daemon's log file, or what it printed when it stopped before opening it.
  for d in munged slurmctld slurmd; do
    f=$tmp/logs/$d.log
    [[ -s "$f" ]] || f=$tmp/logs/$d.out
    files+=("$f")
  done
  for f in "${files[@]}" "$tmp"/logs/*-*.log "$tmp"/*/logs/*.log; do
    [[ -s "$f" ]] || continue
    echo "===== ${f#"$tmp"/}"
    tail -n 60 "$f"
  done
}

cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  ((passed)) || { echo "--- logs (the test did not pass)"; print_logs; }
  local p
  for p in "${drivers[@]}"; do kill "$p" 2>/dev/null; done
  if [[ -S "$tmp/munge/munge.socket" ]] && ((${#pids[@]} >= 2)); then
    # Jobs first, so that no task outlives its slurmd.
    scancel --quiet --user="$(id -un)" 2>/dev/null || true
    for _ in $(seq 20); do [[ -z "$(squeue -h 2>/dev/null)" ]] && break; sleep 0.5; done
  fi
  # slurmd, then slurmctld, then munged; each waited for.
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    p=${pids[i]}
    kill "$p" 2>/dev/null || continue
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null
    wait "$p" 2>/dev/null
  done
  # Anything still started from this cluster (slurmstepd, a task): they carry its SLURM_CONF.
  local e
  for e in /proc/[0-9]*/environ; do
    p=${e#/proc/}; p=${p%/environ}
    ((p == $$)) && continue
    { tr '\0' '\n' <"$e"; } 2>/dev/null | grep -qxF "SLURM_CONF=$tmp/slurm.conf" && kill -9 "$p" 2>/dev/null
  done
  rm -rf "$tmp"
  echo "farm test: $(($(date +%s) - started)) s, cluster stopped, $tmp removed"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

fail() { echo "FAIL: $*"; exit 1; }

# --- munge: its own key, socket, pid and log under $tmp.
mungekey --create --keyfile="$tmp/munge-key/munge.key" || fail "mungekey could not create a key"
chmod 400 "$tmp/munge-key/munge.key"
munged --foreground --force --socket="$tmp/munge/munge.socket" --key-file="$tmp/munge-key/munge.key" \
  --pid-file="$tmp/munge/munged.pid" --log-file="$tmp/logs/munged.log" --seed-file="$tmp/munge/munged.seed" \
  >"$tmp/logs/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [[ -S "$tmp/munge/munge.socket" ]] && break; sleep 0.1; done
munge -n -S "$tmp/munge/munge.socket" 2>/dev/null | unmunge -S "$tmp/munge/munge.socket" >/dev/null 2>&1 ||
  skip "munged did not come up (its log follows)"

# --- slurm: two free localhost ports, the node as slurmd -C sees it, no cgroups, no accounting.
read -r ctld_port slurmd_port < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
node=$(slurmd -C 2>/dev/null | head -n 1)
[[ "$node" == NodeName=* ]] || skip "slurmd -C printed no node line"
host=$(hostname -s)
cat >"$SLURM_CONF" <<EOF
ClusterName=afterglowtest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=$(id -un)
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/logs/slurmctld.log
SlurmdLogFile=$tmp/logs/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
# Listen on 127.0.0.1 only, not on every address (the default).
CommunicationParameters=NoCtldInAddrAny,NoInAddrAny
MailProg=/bin/true
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=farm Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -f "$SLURM_CONF" >"$tmp/logs/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >"$tmp/logs/slurmd.out" 2>&1 &
pids+=($!)

# The unbroken runs meanwhile (without Slurm, the driver's default thread count).
seq_flags=(--size 64x64 --camera-path orbit:1 --spp 1)
scene="$root/scenes/paper.json"
"$bin" render "$scene" --frames 48 "${seq_flags[@]}" --out "$tmp/single-a/f_%04d.exr" \
  2>"$tmp/logs/single-a.log" || fail "the unbroken run (alpha 0.1) failed: $(tail -n 3 "$tmp/logs/single-a.log")"
"$bin" render "$scene" --frames 48 "${seq_flags[@]}" --alpha 0.25 --out "$tmp/single-b/f_%04d.exr" \
  2>"$tmp/logs/single-b.log" || fail "the unbroken run (alpha 0.25) failed: $(tail -n 3 "$tmp/logs/single-b.log")"

state=""
for _ in $(seq 60); do
  state=$(sinfo -h -o %T 2>/dev/null | head -n 1)
  [[ "$state" == idle ]] && break
  for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null || break 2; done
  sleep 0.5
done
[[ "$state" == idle ]] || skip "the Slurm node did not come up (state '${state:-none}'; the logs follow)"
echo "farm test: cluster up in $(($(date +%s) - started)) s: $(sinfo -h -o '%P %D node(s) %c CPUs %T')"

# --- the four sequences, submitted at once (the node runs two one-CPU tasks at a time).
submit() {  # submit NAME EXPECTED_STATUS [driver options] -- [render flags]
  local name=$1
  shift
  timeout 240 "$root/tools/farm/submit.sh" --poll 1 --frames 48 --chunk 12 "$@" >"$tmp/logs/driver-$name.log" 2>&1
}
submit A --bin "$bin" "$scene" "$tmp/a/f_%04d.exr" -- "${seq_flags[@]}" &
drivers+=($!)
FLAKY_BIN=$bin FLAKY_INDEX=2 FLAKY_WRITTEN=6 FLAKY_FLAG=$tmp/flaky-done \
  submit B --bin "$root/tests/farm/flaky-afterglow.sh" "$scene" "$tmp/b/f_%04d.exr" -- \
  "${seq_flags[@]}" --alpha 0.25 &
drivers+=($!)
submit C --bin "$bin" --preroll 0 "$scene" "$tmp/c/f_%04d.exr" -- "${seq_flags[@]}" --alpha 0.25 &
drivers+=($!)
submit D --bin "$bin" "$scene" "$tmp/d/f_%04d.exr" -- "${seq_flags[@]}" --alpha 2 &
drivers+=($!)
# Chunk 2 of B in one go, as a Kubernetes pod runs the script (JOB_COMPLETION_INDEX, no Slurm).
env -u SLURM_CONF JOB_COMPLETION_INDEX=2 AFTERGLOW_BIN="$bin" FARM_SCENE="$scene" \
  FARM_OUT="$tmp/k/f_%04d.exr" FARM_FRAMES=48 FARM_CHUNK=12 \
  "$root/tools/farm/chunk.sbatch" "${seq_flags[@]}" --alpha 0.25 >"$tmp/logs/k8s-chunk.log" 2>&1 ||
  fail "chunk.sbatch with JOB_COMPLETION_INDEX=2 failed: $(tail -n 3 "$tmp/logs/k8s-chunk.log")"

statuses=()
for i in 0 1 2 3; do
  wait "${drivers[i]}"
  statuses+=($?)
done
drivers=()
for name in A B C D; do echo "===== driver $name"; cat "$tmp/logs/driver-$name.log"; done
[[ "${statuses[*]}" == "0 0 0 2" ]] || fail "driver exit statuses A B C D: ${statuses[*]} (expected 0 0 0 2)"

# Submissions per chunk, from the logs (one per task and submission).
count_logs() { find "$tmp/$1/logs" -name "chunk-$2.job*.log" | wc -l; }
# expect_runs SEQ CHUNK N WHY: chunk CHUNK of sequence SEQ was submitted N times.
expect_runs() {
  local runs
  runs=$(count_logs "$1" "$2")
  ((runs == $3)) || fail "sequence ${1^^}: chunk $2 ran $runs times, expected $3 ($4)"
}
for i in 0 1 2 3; do
  expect_runs a $i 1 "once"
  expect_runs c $i 1 "once"
done
for i in 0 1 3; do expect_runs b $i 1 "once"; done
expect_runs b 2 2 "exit 75, then resumed"
for i in 0 1 2 3; do
  expect_runs d $i 1 "exit 2 must not be resubmitted"
  [[ "$(cat "$tmp/d/logs/chunk-$i.exit" 2>/dev/null)" == 2 ]] || fail "sequence D: chunk $i's exit status is not 2"
done
for i in 0 1 2 3; do
  a=$((i * 12))
  [[ -f "$tmp/b/.f_%04d.exr.done-$a-$((a + 11)).json" ]] || fail "sequence B: no done-marker for chunk $i"
done

python3 "$root/tests/farm/check_farm.py" --frames 48 --chunk 12 \
  --single-a "$tmp/single-a" --a "$tmp/a" --single-b "$tmp/single-b" --b "$tmp/b" --c "$tmp/c" \
  --k "$tmp/k" --k-chunk 2 --manifest "$root/tools/farm/afterglow-job.yaml" || fail "image checks (above)"

passed=1
echo "PASS: farm test"
