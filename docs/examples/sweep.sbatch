#!/bin/bash
# A sweep as a Slurm job array: array task K runs point K of `python -m rc_agents.experiments.sweep --list`.
#
# The array must cover the grid: with GRID as below,
#   N=$(python -m rc_agents.experiments.sweep "${GRID[@]}" --list | wc -l)     # 16 here
# and either edit --array=0-$((N - 1)) below or override it when submitting:
#   sbatch --array=0-$((N - 1)) docs/examples/sweep.sbatch
# (`--list` prints INDEX<TAB>NAME<TAB>COMMAND, so `--list | grep` also finds a point's index).
#
# RUNS_DIR must be on a filesystem that every node shares (the login node too, for the report):
# each task writes <RUNS_DIR>/<name>/ and <RUNS_DIR>/<name>.log there. Re-submitting the array is
# safe at any time: a finished point exits at once, an interrupted one resumes from its
# checkpoint.pt (requeued tasks after a preemption or node failure do the same).
#
#SBATCH --job-name=rc_sweep
#SBATCH --array=0-15
#SBATCH --cpus-per-task=1
#SBATCH --ntasks=1
#SBATCH --time=24:00:00
#SBATCH --requeue
#SBATCH --output=slurm-%A_%a.out

set -euo pipefail

# The grid: 2 algos x 2 envs x 2 curricula x 2 seeds = 16 points (indices 0-15).
GRID=(--algos rc_td3 rc_sac --envs rc_envs/finger-spin-v0 rc_envs/walker-run-v0 --curricula auto off --seeds 1 2)
RUNS_DIR=${RUNS_DIR:-$HOME/rc-runs}

# --cpus-per-task matches the torch threads of one run (the agents' default: 1); for more, set
# both, e.g. --cpus-per-task=2 and --extra="--torch-threads 2" after "${GRID[@]}".
srun python -m rc_agents.experiments.sweep "${GRID[@]}" --runs-dir "$RUNS_DIR" --index "$SLURM_ARRAY_TASK_ID"
