#!/bin/bash
# Renders a batch manifest as a Slurm job array: each task renders one
# shard of its frames (vkshade batch --shard auto), skipping frames whose
# output exists, so a requeued, cancelled or resubmitted task renders only
# what is missing.
#
#   mkdir -p logs && sbatch --array=0-7 examples/slurm/frames.sbatch
#
# Any regular range works (--array=1-8, --array=0-14:2); a list that is not
# one (--array=0,1,5) fails in every task before any frame. To re-run one
# task alone, give the array's size; the task ID is then the shard index:
#
#   sbatch --array=2 --export=ALL,VKSHADE_SHARD_COUNT=8 examples/slurm/frames.sbatch
#
# MANIFEST names the manifest (default frames.json), VKSHADE the binary.
# On a GPU partition add, for example, `#SBATCH --gres=gpu:1`.
#SBATCH --job-name=vkshade
#SBATCH --array=0-7
#SBATCH --requeue
#SBATCH --output=logs/%A_%a.out
#SBATCH --open-mode=append
srun "${VKSHADE:-vkshade}" batch "${MANIFEST:-frames.json}" --shard auto --skip-existing --json
