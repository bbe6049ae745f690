#!/usr/bin/env bash
# A sharded ringsweep sweep on a Slurm cluster: one job array, one shard per task, and a
# merge job that runs once every shard has succeeded.
#
#   bash scripts/slurm-sweep.sh PRESET SHARDS OUT_DIR
#
# submits `sbatch --array=1-SHARDS` running `ringsweep sweep PRESET --shard K/SHARDS --out
# OUT_DIR/shard-K` (K = $SLURM_ARRAY_TASK_ID), then `ringsweep merge OUT_DIR/shard-* --out
# OUT_DIR/merged` with --dependency=afterok on the array. A re-queued task whose shard is
# already complete returns at once; a failed or killed one leaves nothing that merge would
# take. Adjust the #SBATCH lines (partition, account, time) to your cluster; the shard
# resources can also be set from the environment: RINGSWEEP_SLURM_CPUS (default 4),
# RINGSWEEP_SLURM_MEM (8G), RINGSWEEP_SLURM_GRES (gpu:1; empty: no GPU request) and
# RINGSWEEP_SLURM_TIME (04:00:00). RINGSWEEP is the binary (default: ringsweep on PATH,
# else target/release/ringsweep).
set -euo pipefail

if [ "$#" -ne 3 ]; then
  echo "usage: bash scripts/slurm-sweep.sh PRESET SHARDS OUT_DIR" >&2
  exit 2
fi
preset="$1"
shards="$2"
out="$3"
case "$shards" in
  '' | *[!0-9]* | 0) echo "SHARDS must be a positive whole number, got '$shards'" >&2; exit 2 ;;
esac
bin="${RINGSWEEP:-$(command -v ringsweep || echo target/release/ringsweep)}"
bin="$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")"
cpus="${RINGSWEEP_SLURM_CPUS:-4}"
mem="${RINGSWEEP_SLURM_MEM:-8G}"
time_limit="${RINGSWEEP_SLURM_TIME:-04:00:00}"
gres="${RINGSWEEP_SLURM_GRES-gpu:1}"
# One GPU per shard (ringsweep falls back to its CPU twin, with a warning, without one).
gres_line=""
if [ -n "$gres" ]; then
  gres_line="#SBATCH --gres=$gres"
fi
mkdir -p "$out/logs"

array_job=$(sbatch --parsable --array="1-$shards" <<SBATCH
#!/usr/bin/env bash
#SBATCH --job-name=ringsweep-shard
#SBATCH --output=$out/logs/shard-%a.out
#SBATCH --time=$time_limit
#SBATCH --cpus-per-task=$cpus
#SBATCH --mem=$mem
$gres_line
set -euo pipefail
"$bin" sweep "$preset" --shard "\$SLURM_ARRAY_TASK_ID/$shards" --out "$out/shard-\$SLURM_ARRAY_TASK_ID"
SBATCH
)

merge_job=$(sbatch --parsable --dependency="afterok:$array_job" <<SBATCH
#!/usr/bin/env bash
#SBATCH --job-name=ringsweep-merge
#SBATCH --output=$out/logs/merge.out
#SBATCH --time=00:30:00
#SBATCH --cpus-per-task=1
#SBATCH --mem=1G
set -euo pipefail
"$bin" merge "$out"/shard-* --out "$out/merged"
SBATCH
)

echo "submitted shards as job $array_job (array 1-$shards) and the merge as job $merge_job"
echo "results: $out/merged (logs in $out/logs)"
echo "merge_job=$merge_job"
