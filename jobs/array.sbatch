#!/bin/bash
# lhmm-mpi on a MareNostrum-type Slurm cluster, restart chaining as a job array: elements
# 1..{{MAX_JOBS}} run one at a time (%1); each continues from the newest checkpoint in
# OUT/checkpoints, and an element that starts after the run has finished exits at once.
# When the run finishes or fails for good the pending elements are cancelled.
# The alternative to chain.sbatch where a site forbids sbatch inside jobs.
# This is a template: render it with scripts/render-job (jobs/README.md).
#
# Slurm reads the #SBATCH lines up to the first command, so keep them together here.
#SBATCH --job-name={{JOB_NAME}}
#SBATCH --account={{ACCOUNT}}
#SBATCH --qos={{QOS}}
#SBATCH --time={{TIME}}
#SBATCH --nodes={{NODES}}
#SBATCH --ntasks={{NTASKS}}
#SBATCH --ntasks-per-node={{TASKS_PER_NODE}}
#SBATCH --cpus-per-task=1
#SBATCH --exclusive
#SBATCH --output=%x-%A_%a.out
#SBATCH --array=1-{{MAX_JOBS}}%1
# SIGTERM {{SIGNAL_SECONDS}} s before the time limit to every task of every step. No "B:":
# that would signal only this batch shell, and the ranks must each write their part of
# the final checkpoint (then lhmm-mpi exits with code 5).
#SBATCH --signal=TERM@{{SIGNAL_SECONDS}}
set -euo pipefail

# CASE, OUT and BINARY are relative to the directory the job was submitted from
# ($SLURM_SUBMIT_DIR, where it runs), or absolute paths of the cluster; a BINARY without a
# "/" is looked up in PATH. LHMM_BINARY, when set in the environment of sbatch, overrides
# BINARY.
CASE="{{CASE}}"
OUT="{{OUT}}"
BINARY="{{BINARY}}"
if [ -n "${LHMM_BINARY:-}" ]; then
    BINARY="$LHMM_BINARY"
fi
# What the site must provide, loaded by MODULES (the site's module names, `module avail`;
# "": nothing is loaded, the environment of sbatch is already set up):
#   - the MPI library that lhmm-mpi was built with (its shared libraries; its mpirun for
#     LAUNCHER=mpirun; for LAUNCHER=srun a Slurm MPI plugin it supports, SRUN_MPI below);
#   - a parallel (MPI-enabled) HDF5 built with that same MPI, the one lhmm-mpi was built
#     against (HDF5_DIR at build time).
# Build lhmm-mpi on the cluster with these modules loaded (cargo build --release); the job
# stops before the run if the program does not find its libraries.
MODULES="{{MODULES}}"
LAUNCHER="{{LAUNCHER}}"
# srun's MPI plugin, srun --mpi=SRUN_MPI (pmix, pmi2, ...; `srun --mpi=list`); empty: plain
# srun, the site's MpiDefault (with MpiDefault=none an MPI program cannot start under srun).
SRUN_MPI="{{SRUN_MPI}}"
NTASKS="{{NTASKS}}"
TIME_SECONDS="{{TIME_SECONDS}}"
SIGNAL_SECONDS="{{SIGNAL_SECONDS}}"
EXTRA_ARGS=({{EXTRA_ARGS}})

SUMMARY="$OUT/summary.json"

: "${SLURM_ARRAY_JOB_ID:?not inside a Slurm job array: submit this script with sbatch}"
ELEMENT="${SLURM_ARRAY_TASK_ID:?}"
LAST="${SLURM_ARRAY_TASK_MAX:-$ELEMENT}"

# Relative paths are the submission directory's (Slurm starts there unless --chdir).
cd "${SLURM_SUBMIT_DIR:-.}"

# One rank per core: nothing may start threads behind MPI's back (BLAS, HDF5 filters).
export OMP_NUM_THREADS=1

# module load MODULES (a space-separated list; empty: the environment is already set up).
load_modules() {
    local mods
    read -ra mods <<<"$MODULES"
    if [ ${#mods[@]} -eq 0 ]; then
        return 0
    fi
    if ! type module >/dev/null 2>&1; then
        echo "error: MODULES is '$MODULES' but this shell has no 'module' command;" \
            "render with --modules '' when the environment is set up otherwise" >&2
        exit 4
    fi
    # Lmod and Environment Modules are not written for `set -u`.
    set +u
    module load "${mods[@]}"
    set -u
}

# The program and the case must be there, and the program must find its shared libraries
# (the MPI and HDF5 of MODULES): stop now rather than in every rank's MPI_Init.
check_program() {
    local path missing
    if ! path="$(command -v "$BINARY")"; then
        echo "error: the program '$BINARY' is not found from $PWD; render with --job-binary" \
            "PATH (relative to the submission directory), or set LHMM_BINARY when submitting" >&2
        exit 4
    fi
    if command -v ldd >/dev/null 2>&1; then
        missing="$(ldd "$path" 2>/dev/null | grep 'not found' || true)"
        if [ -n "$missing" ]; then
            echo "error: $path does not find its shared libraries (MODULES is '$MODULES'):" >&2
            echo "$missing" >&2
            exit 4
        fi
    fi
    if [ ! -f "$CASE" ]; then
        echo "error: the case file '$CASE' is not found from $PWD" >&2
        exit 2
    fi
}

# Run lhmm-mpi ARGS... on every task through LAUNCHER; sets RC to its exit code.
run_program() {
    RC=0
    case "$LAUNCHER" in
        srun)
            # srun takes the task layout from the allocation; the --signal above reaches
            # the ranks directly. --mpi tells the MPI library its rank (PMIx, PMI-2).
            local mpi=()
            if [ -n "$SRUN_MPI" ]; then
                mpi=(--mpi="$SRUN_MPI")
            fi
            srun "${mpi[@]}" --cpu-bind=cores "$BINARY" "$@" || RC=$?
            ;;
        mpirun)
            # Slurm's --signal reaches the job steps (mpirun's daemons), not mpirun in the
            # batch step, and mpirun turns SIGTERM into a kill a few seconds later. mpirun
            # forwards SIGUSR1 to every rank, so send that ourselves, early enough that it
            # comes before Slurm's TERM (which Slurm may send up to 60 s early).
            mpirun -n "$NTASKS" --map-by core --bind-to core "$BINARY" "$@" &
            local pid=$! at=$((TIME_SECONDS - SIGNAL_SECONDS - 90))
            (
                # sleep without our stdout/stderr: an orphaned sleep must not hold them open.
                while [ "$SECONDS" -lt "$at" ]; do sleep 5 >/dev/null 2>&1; done
                echo "time limit near: SIGUSR1 to mpirun (checkpoint and exit)" >&2
                kill -USR1 "$pid" 2>/dev/null || true
            ) &
            local watchdog=$!
            wait "$pid" || RC=$?
            kill "$watchdog" 2>/dev/null || true
            wait "$watchdog" 2>/dev/null || true
            ;;
        *)
            echo "error: LAUNCHER is '$LAUNCHER'; allowed: srun, mpirun" >&2
            exit 2
            ;;
    esac
}

# What an exit code of lhmm-mpi means.
explain() {
    case "$1" in
        0) echo "finished" ;;
        2) echo "bad input (case or command line): fix the case, see the error above" ;;
        3) echo "numerical stop (the message above names the particle, step and cause)" ;;
        4) echo "I/O or parallel failure (file system, MPI, a rank lost; the message above names the rank and file): the newest checkpoint is intact, resubmit once fixed" ;;
        5) echo "interrupted by the time limit after writing a checkpoint" ;;
        *) echo "unexpected exit code $1 (killed, or the launcher failed)" ;;
    esac
}

# Cancel the elements still waiting (the run finished or cannot go on).
cancel_pending() {
    if scancel --state=PENDING "$SLURM_ARRAY_JOB_ID"; then
        echo "cancelled the pending elements of job array $SLURM_ARRAY_JOB_ID"
    else
        echo "warning: could not cancel the pending elements; they will exit at once if the" \
            "run finished, otherwise cancel them by hand: scancel $SLURM_ARRAY_JOB_ID" >&2
    fi
}

echo "array element $ELEMENT/$LAST, job ${SLURM_ARRAY_JOB_ID}_$ELEMENT, started $(date -Is)"

if [ -f "$SUMMARY" ]; then
    echo "$SUMMARY exists: the run is finished, nothing to do"
    exit 0
fi

load_modules
check_program
mkdir -p "$OUT"

# A checkpoint in OUT means an earlier element was interrupted: continue from the newest.
# The earlier element has ended (this one starts only after it), so an output lock it left
# (killed past its time limit, perhaps on another node) is stale: remove it.
rm -f "$OUT/lhmm-mpi.lock"
RESTART=()
if compgen -G "$OUT/checkpoints/checkpoint-*.h5" >/dev/null; then
    RESTART=(--restart latest)
fi

echo "$NTASKS ranks ($LAUNCHER${SRUN_MPI:+ --mpi=$SRUN_MPI}), program $BINARY, case $CASE," \
    "out $OUT, ${RESTART[*]:-from scratch}"
run_program "$CASE" --out "$OUT" "${RESTART[@]}" "${EXTRA_ARGS[@]}"
echo "lhmm-mpi exited with $RC: $(explain "$RC")"

case "$RC" in
    0)
        if [ -f "$SUMMARY" ]; then
            echo "the run is finished: $SUMMARY"
            cancel_pending
            exit 0
        fi
        echo "error: exit code 0 but no $SUMMARY; stopping the array" >&2
        cancel_pending
        exit 1
        ;;
    5)
        if [ "$ELEMENT" -lt "$LAST" ]; then
            echo "the next element restarts from the newest checkpoint"
            exit 0
        fi
        echo "the array ended after $LAST elements before the run finished; render it with a" \
            "larger --max-jobs and submit it again: it continues from $OUT/checkpoints" >&2
        exit 5
        ;;
    *)
        # 2, 3, 4: the next element would fail the same way; anything else is not an
        # interruption with a checkpoint either.
        echo "the array stops: $(explain "$RC")" >&2
        cancel_pending
        exit "$RC"
        ;;
esac
