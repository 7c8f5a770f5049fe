#!/bin/bash
#SBATCH --array=1-16
#SBATCH --cpus-per-task=4
bikecheck sweep small_angle_map.toml --out /shared/sam --jobs "$SLURM_CPUS_PER_TASK" \
    --shard "$SLURM_ARRAY_TASK_ID/16" "$@"
