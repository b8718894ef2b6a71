"""The long stages on a real Dask cluster: `dask scheduler` and `dask worker --nworkers 2` started as
processes on localhost, as the scale page tells a reader to start them on several machines. Labels
and sweep cells computed through it equal the local ones. The processes are always stopped."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import lfpid
from lfpid.profile import Budget
from lfpid.controller import Theta, manual_fuzzy_theta
from lfpid.labelling import label_dataset, read_labels
from lfpid.robustness import ControllerSpec, sweep
from lfpid.synthesis import synthesize

DASK = Path(sys.executable).with_name("dask")
TINY = Budget(population=5, generations=1, polish_evals=3, steps=120)
CELLS = [{"robot": "franka", "scenario": "none", "seed": 0, "pipeline": 0},
         {"robot": "franka", "scenario": "mixed", "seed": 1, "pipeline": 0}]


def _start(args, log):
    # the workers import the lfpid this test imports (an editable install may point elsewhere)
    path = os.pathsep.join([str(Path(lfpid.__file__).parents[1]), os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": path}
    return subprocess.Popen([str(DASK), *args], stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env=env)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    from distributed import Client
    tmp = tmp_path_factory.mktemp("cluster")
    address_file, log = tmp / "scheduler.json", open(tmp / "cluster.log", "w")
    procs = [_start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                     "--scheduler-file", str(address_file)], log)]
    try:
        deadline = time.monotonic() + 60
        while not address_file.exists():
            assert time.monotonic() < deadline and procs[0].poll() is None, (tmp / "cluster.log").read_text()
            time.sleep(0.2)
        procs.append(_start(["worker", "--scheduler-file", str(address_file), "--nworkers", "2", "--nthreads", "1",
                             "--no-dashboard", "--local-directory", str(tmp)], log))
        with Client(scheduler_file=str(address_file)) as client:
            client.wait_for_workers(2, timeout=120)
            yield client.scheduler.address
    finally:
        for p in reversed(procs):
            with_group = os.getpgid(p.pid) if p.poll() is None else None
            if with_group is not None:
                os.killpg(with_group, signal.SIGTERM)
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
        log.close()
    assert all(p.poll() is not None for p in procs)


def test_labels_through_the_cluster_equal_the_local_ones(cluster, tmp_path):
    synthesize("kuka", 2, 3, tmp_path / "local")
    synthesize("kuka", 2, 3, tmp_path / "remote")
    local = label_dataset(tmp_path / "local", TINY, seed=0, workers=1, progress=False)
    remote = label_dataset(tmp_path / "remote", TINY, seed=0, scheduler=cluster, progress=False)
    assert sorted(remote) == sorted(local) and len(local) == 3
    a, b = read_labels(tmp_path / "local"), read_labels(tmp_path / "remote")
    for vid in local:
        assert a[vid].z == b[vid].z and a[vid].rmse == b[vid].rmse


def test_sweep_cells_through_the_cluster_equal_the_local_ones(cluster, tmp_path, robots):
    from stable_baselines3 import PPO

    from lfpid.adapt_env import AdaptEnv
    n = robots["franka"].n_dof
    env = AdaptEnv(robots["franka"], episode_steps=10)
    from lfpid.cache import store
    from lfpid.ppo import save_model
    save_model(PPO("MlpPolicy", env, device="cpu", seed=0, policy_kwargs={"net_arch": [16]}), tmp_path / "p.zip")
    store(tmp_path / "result.json", {}, "test", files=[tmp_path / "p.zip"])      # as train_ppo records its policy
    env.close()
    fuzzy = manual_fuzzy_theta(n).pack()
    controllers = {"franka": [ControllerSpec("PID", Theta.default(n).pack()), ControllerSpec("manual fuzzy-PID", fuzzy),
                              ControllerSpec("fuzzy+RL", fuzzy, policy=str(tmp_path / "p.zip"))]}
    local = sweep(CELLS, controllers, tmp_path / "local", 1, 60, workers=1, progress=False)
    remote = sweep(CELLS, controllers, tmp_path / "remote", 1, 60, scheduler=cluster, progress=False)
    for a, b in zip(local, remote):
        assert a["episodes"] == b["episodes"] and a["scenario"] == b["scenario"] and a["key"] == b["key"]
    assert np.isfinite(local[1]["episodes"]["fuzzy+RL"][0]["mae_deg"])
