#!/usr/bin/env bash
# Renders a sequence on a Slurm cluster as a job array of chunks (tools/farm/chunk.sbatch), waits for it,
# and resubmits the chunks that left no done-marker, at most --retries times (docs/farm.md).
#
# Usage: tools/farm/submit.sh --frames N --chunk C [options] SCENE OUT_PATTERN [-- RENDER_FLAGS...]
#   --frames N        frames in the sequence
#   --chunk C         frames a chunk writes (the array is 0..ceil(N/C)-1)
#   --preroll P       pre-roll of every chunk (default: the renderer's, 44 at alpha 0.1)
#   --bin PATH        the renderer (default: $AFTERGLOW_BIN, else build/afterglow in this checkout)
#   --logs DIR        one log per task and submission, chunk-INDEX.jobJOB.log, and the exit statuses
#                     (default: OUT_PATTERN's folder/logs)
#   --retries R       resubmissions of unfinished chunks (default 2)
#   --poll S          seconds between queue checks (default 5)
#   --sbatch-arg ARG  passed to sbatch, repeatable (e.g. --sbatch-arg=--partition=render --sbatch-arg=--time=2:00:00)
# SCENE, OUT_PATTERN and the logs must be on a file system every node sees; paths are made absolute.
#
# Exit status: 0 every chunk's marker is there; 1 some chunks are unfinished after the retries; 2 bad
# usage, or a chunk failed with 2 (bad input: never resubmitted, it would fail the same way).
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)

usage() { sed -n '5,16p' "$0" | sed 's/^# \{0,1\}//' >&2; exit "${1:-2}"; }
die() { echo "submit.sh: $*" >&2; exit 2; }

frames="" chunk="" preroll="" logs="" retries=2 poll=5
bin=${AFTERGLOW_BIN:-$root/build/afterglow}
sbatch_args=()
positional=()
while (($#)); do
  # --name=value is --name value.
  [[ $1 == --?*=* ]] && set -- "${1%%=*}" "${1#*=}" "${@:2}"
  case "$1" in
    --frames) frames=${2:?}; shift 2 ;;
    --chunk) chunk=${2:?}; shift 2 ;;
    --preroll) preroll=${2:?}; shift 2 ;;
    --bin) bin=${2:?}; shift 2 ;;
    --logs) logs=${2:?}; shift 2 ;;
    --retries) retries=${2:?}; shift 2 ;;
    --poll) poll=${2:?}; shift 2 ;;
    --sbatch-arg) sbatch_args+=("${2:?}"); shift 2 ;;
    -h|--help) usage 0 ;;
    --) shift; break ;;
    -*) die "unknown option '$1' (see --help)" ;;
    *) positional+=("$1"); shift ;;
  esac
done
render_flags=("$@")
((${#positional[@]} == 2)) || usage
[[ "$frames" =~ ^[1-9][0-9]*$ ]] || die "--frames: a positive number, got '$frames'"
[[ "$chunk" =~ ^[1-9][0-9]*$ ]] || die "--chunk: a positive number, got '$chunk'"
[[ -z "$preroll" || "$preroll" =~ ^[0-9]+$ ]] || die "--preroll: a number, got '$preroll'"
[[ "$retries" =~ ^[0-9]+$ ]] || die "--retries: a number, got '$retries'"
command -v sbatch >/dev/null || die "sbatch not found (Debian: apt-get install slurm-client)"

scene=$(realpath -m "${positional[0]}")
out=$(realpath -m "${positional[1]}")
[[ "$(basename "$out")" == *%* ]] || die "OUT_PATTERN needs a frame number, e.g. f_%04d.exr: '${positional[1]}'"
[[ -z "$logs" ]] && logs=$(dirname "$out")/logs
logs=$(realpath -m "$logs")
[[ "$bin" == */* ]] && bin=$(realpath -m "$bin")
mkdir -p "$logs" "$(dirname "$out")"

chunks=$(((frames + chunk - 1) / chunk))
# The renderer's marker for chunk i: beside the first output, named after the pattern, B clamped.
marker() {
  local a=$(($1 * chunk)) b=$((($1 + 1) * chunk - 1))
  ((b > frames - 1)) && b=$((frames - 1))
  echo "$(dirname "$out")/.$(basename "$out").done-$a-$b.json"
}

export AFTERGLOW_BIN=$bin FARM_SCENE=$scene FARM_OUT=$out FARM_FRAMES=$frames FARM_CHUNK=$chunk \
       FARM_STATUS_DIR=$logs
if [[ -n "$preroll" ]]; then export FARM_PREROLL=$preroll; else unset FARM_PREROLL; fi

todo=()
for ((i = 0; i < chunks; i++)); do
  [[ -e "$(marker "$i")" ]] || todo+=("$i")
done
if ((${#todo[@]} == 0)); then
  echo "submit.sh: all $chunks chunks are done already"
  exit 0
fi

bad=()
for ((attempt = 0; attempt <= retries && ${#todo[@]}; attempt++)); do
  list=$(IFS=,; echo "${todo[*]}")
  for i in "${todo[@]}"; do rm -f "$logs/chunk-$i.exit"; done
  job=$(sbatch --parsable --export=ALL --array="$list" --output="$logs/chunk-%a.job%A.log" "${sbatch_args[@]}" \
        "$here/chunk.sbatch" "${render_flags[@]}")
  job=${job%%;*}
  echo "submit.sh: job $job, chunks $list (submission $((attempt + 1)) of at most $((retries + 1)))"
  # Waits while any task of the array is pending or running (squeue forgets it once all are done).
  while [[ -n "$(squeue -h -j "$job" -o %i 2>/dev/null)" ]]; do sleep "$poll"; done

  left=()
  for i in "${todo[@]}"; do
    [[ -e "$(marker "$i")" ]] && continue
    rc=$(cat "$logs/chunk-$i.exit" 2>/dev/null || echo "none")
    echo "submit.sh: chunk $i has no done-marker (exit status: $rc; log: $logs/chunk-$i.job$job.log)"
    # Bad input fails the same way every time: never resubmitted.
    if [[ "$rc" == 2 ]]; then bad+=("$i"); else left+=("$i"); fi
  done
  todo=("${left[@]}")
done
if ((${#bad[@]})); then
  echo "submit.sh: chunks $(IFS=,; echo "${bad[*]}") failed with bad input (exit 2); not resubmitted" >&2
fi
if ((${#todo[@]})); then
  echo "submit.sh: chunks $(IFS=,; echo "${todo[*]}") are unfinished after $retries resubmissions" >&2
fi
((${#bad[@]})) && exit 2
((${#todo[@]})) && exit 1
echo "submit.sh: all $chunks chunks are done"
exit 0
