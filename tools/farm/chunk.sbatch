#!/usr/bin/env bash
# One chunk of a sequence (docs/farm.md): a Slurm array task, a Kubernetes Indexed Job pod, or a plain
# shell. The chunk's index comes from SLURM_ARRAY_TASK_ID, else JOB_COMPLETION_INDEX, else FARM_INDEX;
# chunk i writes frames i*FARM_CHUNK .. (i+1)*FARM_CHUNK-1 (the renderer clamps the last to the sequence)
# after its pre-roll, then its done-marker.
#
#   AFTERGLOW_BIN  the renderer (default: afterglow on PATH)
#   FARM_SCENE     the scene file
#   FARM_OUT       the output pattern with a frame number, e.g. /shared/seq/f_%04d.exr
#   FARM_FRAMES    frames in the whole sequence
#   FARM_CHUNK     frames a chunk writes
#   FARM_PREROLL   frames rendered unwritten before the chunk (default: the renderer's, 44 at alpha 0.1)
#   FARM_STATUS_DIR  if set, the chunk's exit status goes to FARM_STATUS_DIR/chunk-INDEX.exit (the driver,
#                  tools/farm/submit.sh, reads it: an index that failed with 2, bad input, is not resubmitted)
#   LP_NUM_THREADS lavapipe's worker threads (default: the task's CPUs, SLURM_CPUS_PER_TASK, else 1)
#   arguments      extra render flags, passed to the renderer as they are (e.g. --camera-path orbit:1 --spp 1)
#
# Direct use, four chunks of a 48-frame sequence (tools/farm/submit.sh does this and resubmits failures):
#   AFTERGLOW_BIN=$PWD/build/afterglow FARM_SCENE=$PWD/scenes/paper.json FARM_OUT=$PWD/out/seq/f_%04d.exr \
#   FARM_FRAMES=48 FARM_CHUNK=12 sbatch --array=0-3 tools/farm/chunk.sbatch --size 64x64 --camera-path orbit:1
#
# The render runs with --resume: a chunk run again after a failure writes from its first missing frame
# (after the same pre-roll, so the same bytes), and one whose marker exists does nothing.
#
# Exit status: the renderer's (0 done, 2 bad input: never retry, 3 no usable device, 75 transient: retry,
# 130 or 143 interrupted by SIGINT or SIGTERM, e.g. at a time limit), or 2 when this script's own settings
# are wrong.
#
#SBATCH --job-name=afterglow
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --output=afterglow-%A_%a.log
set -uo pipefail

fail() { echo "chunk.sbatch: $*" >&2; exit 2; }

index=${SLURM_ARRAY_TASK_ID:-${JOB_COMPLETION_INDEX:-${FARM_INDEX:-}}}
[[ "$index" =~ ^[0-9]+$ ]] || fail "no chunk index: set SLURM_ARRAY_TASK_ID (sbatch --array), JOB_COMPLETION_INDEX or FARM_INDEX"
for v in FARM_SCENE FARM_OUT FARM_FRAMES FARM_CHUNK; do
  [[ -n "${!v:-}" ]] || fail "$v is not set"
done
[[ "$FARM_FRAMES" =~ ^[1-9][0-9]*$ ]] || fail "FARM_FRAMES must be a positive number, got '$FARM_FRAMES'"
[[ "$FARM_CHUNK" =~ ^[1-9][0-9]*$ ]] || fail "FARM_CHUNK must be a positive number, got '$FARM_CHUNK'"
bin=${AFTERGLOW_BIN:-afterglow}

# One lavapipe thread per CPU the task was given (a GPU ignores it).
export LP_NUM_THREADS=${LP_NUM_THREADS:-${SLURM_CPUS_PER_TASK:-1}}

first=$((index * FARM_CHUNK))
last=$((first + FARM_CHUNK - 1))
preroll=()
[[ -n "${FARM_PREROLL:-}" ]] && preroll=(--preroll "$FARM_PREROLL")

status_file=""
if [[ -n "${FARM_STATUS_DIR:-}" ]]; then
  mkdir -p "$FARM_STATUS_DIR"
  status_file="$FARM_STATUS_DIR/chunk-$index.exit"
  rm -f "$status_file"
fi

mkdir -p "$(dirname "$FARM_OUT")"
echo "chunk $index: frames $first-$last of $FARM_FRAMES, pre-roll ${FARM_PREROLL:-default}, LP_NUM_THREADS=$LP_NUM_THREADS," \
     "on $(hostname) at $(date -u +%FT%TZ)"
"$bin" render "$FARM_SCENE" --frames "$FARM_FRAMES" --frame-range "$first:$last" "${preroll[@]}" --resume \
    --out "$FARM_OUT" "$@"
rc=$?
echo "chunk $index: exit $rc at $(date -u +%FT%TZ)"
[[ -n "$status_file" ]] && echo "$rc" >"$status_file"
exit "$rc"
