#!/bin/bash
# The sweep's shards as a job array (shards.sbatch, beside this file), then the merge once
# every shard has succeeded. Run from the folder holding shards.sbatch and the sweep file
# (the jobs start there). Edit both for your sweep: its file, the output folder on the shared
# file system, the number of shards (in --array and in --shard) and the CPUs per shard.
set -euo pipefail
jid=$(sbatch --parsable shards.sbatch)
sbatch --dependency=afterok:$jid --wrap "bikecheck merge /shared/sam"
