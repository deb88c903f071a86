#!/bin/sh
# Stands in for the renderer in the farm test (tests/farm/run_farm_test.sh). The first run of chunk
# FLAKY_INDEX renders only the first FLAKY_WRITTEN frames of its range (after the same pre-roll), drops the
# marker of that shorter range and exits 75, as a chunk whose device was lost part-way does. Every other
# run is the renderer itself: the resubmitted chunk resumes from its first missing frame.
#   FLAKY_BIN, FLAKY_INDEX, FLAKY_WRITTEN, FLAKY_FLAG (a file: it exists once the failure has happened)
if [ "${SLURM_ARRAY_TASK_ID:-}" != "$FLAKY_INDEX" ] || [ -e "$FLAKY_FLAG" ]; then
  exec "$FLAKY_BIN" "$@"
fi
: >"$FLAKY_FLAG"
a=$((FLAKY_INDEX * FARM_CHUNK))
short=$a:$((a + FLAKY_WRITTEN - 1))
# The same arguments with the range cut short.
n=$#
i=0
prev=""
while [ "$i" -lt "$n" ]; do
  arg=$1
  shift
  [ "$prev" = "--frame-range" ] && arg=$short
  set -- "$@" "$arg"
  prev=$arg
  i=$((i + 1))
done
"$FLAKY_BIN" "$@" || exit
rm -f "$(dirname "$FARM_OUT")/.$(basename "$FARM_OUT").done-$a-$((a + FLAKY_WRITTEN - 1)).json"
echo "flaky-afterglow: chunk $FLAKY_INDEX stopped after frame $((a + FLAKY_WRITTEN - 1)): exit 75" >&2
exit 75
