"""The sweep's engines beyond this machine's pool: a Slurm job array through submitit, Ray tasks.

Both run ``rc_agents.experiments.grid.run_point`` on the worker, which derives the point's command there and
then: a finished point is skipped and one with a ``checkpoint.pt`` resumes, so a requeued job or a
retried task continues its run. ``runs_dir`` must be on a filesystem every worker shares. The
engines are imported only here, when their backend runs (extras ``slurm`` and ``ray``).
"""

from __future__ import annotations

import os
from typing import Any

from tqdm import tqdm

from rc_agents.experiments.grid import Point, SweepArgs, command, run_point, torch_threads


class PointJob:
    """submitit's callable for one point; its ``checkpoint`` makes a timed-out or preempted job
    requeue with the same point, which resumes from the run's checkpoint."""

    def __call__(self, point: Point, args: SweepArgs) -> str:
        name, _ = command(point, args)
        if not run_point(point, args):
            raise RuntimeError(f"{name} failed: see {os.path.join(args.runs_dir, name)}.log")
        return name

    def checkpoint(self, point: Point, args: SweepArgs) -> Any:
        """The same call again (submitit's requeue hook)."""
        import submitit

        return submitit.helpers.DelayedSubmission(self, point, args)


def run_submitit(todo: list[Point], args: SweepArgs) -> int:
    """Submit ``todo`` as one job array, wait for it and return the number of failed runs."""
    import submitit

    folder = args.submitit_dir or os.path.join(args.runs_dir, "submitit")
    retries = {f"{c}_max_num_timeout": args.max_retries for c in ("slurm", "local")}
    executor = submitit.AutoExecutor(folder=folder, cluster=args.submitit_cluster, **retries)
    params = {"slurm_partition": args.slurm_partition, "slurm_array_parallelism": args.jobs}
    executor.update_parameters(
        name="rc_sweep",
        nodes=1,
        tasks_per_node=1,
        cpus_per_task=torch_threads(args.extra),
        timeout_min=args.timeout_min,
        **{k: v for k, v in params.items() if v is not None},
    )
    jobs = executor.map_array(PointJob(), todo, [args] * len(todo))
    names = {job.job_id: command(point, args)[0] for job, point in zip(jobs, todo, strict=True)}
    failed = 0
    with tqdm(total=len(jobs), unit="run", desc=f"submitit ({len(jobs)} jobs)") as bar:
        arrays = sorted({job.job_id.split("_")[0] for job in jobs})  # Slurm: ARRAY_TASK
        bar.write(f"submitted {' '.join(arrays)}: job files and logs in {folder}")
        for job in submitit.helpers.as_completed(jobs):
            try:
                job.result()
                bar.write(f"finished {names[job.job_id]}")
            except Exception as e:  # the run's failure, or a job that died or ran out of requeues
                failed += 1
                bar.write(f"FAILED   {names[job.job_id]} (job {job.job_id}): {e}")
            bar.update()
    return failed


def run_ray(todo: list[Point], args: SweepArgs) -> int:
    """Run ``todo`` as Ray tasks of ``--torch-threads`` CPUs each (at most ``--jobs`` in flight)
    and return the number of failed runs; a local Ray is started when none is connected."""
    import ray

    started = not ray.is_initialized()
    if started:
        ray.init(address=args.address)
    task = ray.remote(num_cpus=torch_threads(args.extra), max_retries=args.max_retries)(run_point)
    waiting, running, failed = list(reversed(todo)), {}, 0
    with tqdm(total=len(todo), unit="run", desc="ray") as bar:
        while waiting or running:
            while waiting and len(running) < (args.jobs or len(todo)):
                point = waiting.pop()
                running[task.remote(point, args)] = point
            [ref], _ = ray.wait(list(running), num_returns=1)
            name, _ = command(running.pop(ref), args)
            try:
                ok = ray.get(ref)
            except ray.exceptions.RayError as e:  # out of retries, or the task raised
                ok = False
                bar.write(f"error    {name}: {e}")
            failed += not ok
            bar.write(f"{'finished' if ok else 'FAILED  '} {name}")
            bar.update()
    if started:
        ray.shutdown()
    return failed
