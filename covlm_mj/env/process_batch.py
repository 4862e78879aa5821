"""P processes x K worlds: an SB3 VecEnv whose worker processes each step a batch of K worlds.

On a machine with more cores than one process can fill (the worlds' Python runs on one thread per
process; only their physics is threaded), P workers each hold a :class:`~covlm_mj.env.vec_env.BatchedVecEnv`
of K worlds and answer one message per step for all of them, so the cost of a message is paid per batch,
not per world as with SB3's SubprocVecEnv. World i of the VecEnv is world i % K of worker i // K, and
seeding gives world i the seed s + i, as SB3's VecEnvs do, so P x K = 1 x (P K) = the subprocess path,
episode for episode.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
from collections.abc import Sequence
from multiprocessing.connection import Connection
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.env.vec_env import BatchedVecEnv


def _worker(remote: Connection, configs: list[EnvConfig], physics_threads: int) -> None:
    """A worker's loop: build its K worlds, then answer (command, payload) messages until "close"."""
    for sig in (signal.SIGINT, signal.SIGTERM):  # the main process checkpoints and closes workers
        signal.signal(sig, signal.SIG_IGN)
    os.environ.setdefault("LP_NUM_THREADS", "0")  # P processes fill the cores: no render threads
    venv = BatchedVecEnv([DrivingEnv(c) for c in configs], physics_threads)
    try:
        while True:
            cmd, data = remote.recv()
            if cmd == "step":
                venv.step_async(data)
                remote.send(venv.step_wait())
            elif cmd == "reset":
                seeds, options = data
                venv._seeds, venv._options = seeds, options
                remote.send((venv.reset(), venv.reset_infos))
            elif cmd == "env_method":
                name, args, kwargs, indices = data
                remote.send(venv.env_method(name, *args, indices=indices, **kwargs))
            elif cmd == "get_attr":
                remote.send(venv.get_attr(data[0], indices=data[1]))
            elif cmd == "set_attr":
                remote.send(venv.set_attr(data[0], data[1], indices=data[2]))
            elif cmd == "spaces":
                remote.send((venv.observation_space, venv.action_space, venv.metadata))
            elif cmd == "close":
                break
            else:
                raise NotImplementedError(f"unknown worker command {cmd!r}")
    except EOFError:  # the main process went away
        pass
    finally:
        venv.close()
        remote.close()


class ProcessBatchVecEnv(VecEnv):
    """`len(configs)` worlds in `processes` worker processes (equal batches, in order)."""

    def __init__(
        self,
        configs: Sequence[EnvConfig],
        processes: int,
        physics_threads: int = 1,
        start_method: str = "forkserver",
    ):
        n = len(configs)
        if processes < 1 or n % processes:
            raise ValueError(f"{n} worlds cannot be split evenly over {processes} processes")
        self.k = n // processes
        ctx = mp.get_context(start_method)
        self.remotes, self.processes = [], []
        for p in range(processes):
            ours, theirs = ctx.Pipe()
            chunk = list(configs[p * self.k : (p + 1) * self.k])
            proc = ctx.Process(target=_worker, args=(theirs, chunk, physics_threads), daemon=True)
            proc.start()
            theirs.close()
            self.remotes.append(ours)
            self.processes.append(proc)
        self.remotes[0].send(("spaces", None))
        obs_space, action_space, self.metadata = self.remotes[0].recv()
        super().__init__(n, obs_space, action_space)
        self.closed = False

    # --- VecEnv API --------------------------------------------------------------------------------
    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        for p, remote in enumerate(self.remotes):
            remote.send(("step", actions[p * self.k : (p + 1) * self.k]))

    def step_wait(self) -> VecEnvStepReturn:
        parts = [remote.recv() for remote in self.remotes]
        obs = {key: np.concatenate([part[0][key] for part in parts]) for key in parts[0][0]}
        rewards = np.concatenate([part[1] for part in parts])
        dones = np.concatenate([part[2] for part in parts])
        infos = [info for part in parts for info in part[3]]
        return obs, rewards, dones, infos

    def reset(self):
        for p, remote in enumerate(self.remotes):
            part = slice(p * self.k, (p + 1) * self.k)
            remote.send(("reset", (self._seeds[part], self._options[part])))
        parts = [remote.recv() for remote in self.remotes]
        self.reset_infos = [info for _, infos in parts for info in infos]
        self._reset_seeds()
        self._reset_options()
        return {key: np.concatenate([obs[key] for obs, _ in parts]) for key in parts[0][0]}

    def close(self) -> None:
        if self.closed:
            return
        for remote in self.remotes:
            try:
                remote.send(("close", None))
            except (BrokenPipeError, EOFError):
                pass
        for proc in self.processes:
            proc.join(timeout=30)
        self.closed = True

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._per_world("get_attr", indices, lambda local: (attr_name, local))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._per_world("set_attr", indices, lambda local: (attr_name, value, local))

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs):
        return self._per_world(
            "env_method", indices, lambda local: (method_name, method_args, method_kwargs, local)
        )

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))  # worlds are bare DrivingEnvs

    def _per_world(self, cmd: str, indices: VecEnvIndices, payload) -> list[Any]:
        """Send `cmd` to the workers holding `indices`, each with its local indices; results in order."""
        wanted = list(self._get_indices(indices))
        by_worker: dict[int, list[int]] = {}
        for i in wanted:
            by_worker.setdefault(i // self.k, []).append(i % self.k)
        for p, local in by_worker.items():
            self.remotes[p].send((cmd, payload(local)))
        answers = {p: iter(self.remotes[p].recv() or [None] * len(local)) for p, local in by_worker.items()}
        return [next(answers[i // self.k]) for i in wanted]
