"""The `device` key: networks, loss, replay storage and torch-native envs on that device, Gymnasium
envs on the CPU with each step moved once (a CUDA machine runs that test; a CPU-only one skips it).
On the CPU, what can go wrong is a needless copy: no env gets a device cast."""

from __future__ import annotations

import pytest
import torch

from conftest import SMALL, compose_config, run_train
from rlpipe.trainer import setup


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device here: on the CPU everything is")
@pytest.mark.parametrize("device", ["cuda"])
@pytest.mark.parametrize("backend", ["torch", "gymnasium"])
def test_every_part_of_a_several_seed_run_is_on_the_device(tmp_path, device, backend):
    cfg = compose_config([*SMALL, "num_seeds=2", f"device={device}", f"env.backend={backend}"])
    run = setup(cfg, tmp_path / "run", resume=False, member_seeds=None)
    want = torch.device(device)
    assert all(p.device.type == want.type for p in run.agent.loss.parameters())
    assert all(b.device.type == want.type for b in run.agent.collect_policy.buffers())
    batch = next(iter(run.collector))
    assert batch.device is None or batch.device.type == want.type
    assert batch["observation"].device.type == want.type  # moved once per step when the env is Gymnasium's
    run.agent.replay_buffer.extend(batch)
    assert run.agent.replay_buffer.sample()["observation"].device.type == want.type
    base = run.eval_env.base_env
    assert (base.device or torch.device("cpu")).type == (want.type if backend == "torch" else "cpu")
    assert run.eval_env.reset()["observation"].device.type == want.type
    run.collector.shutdown()


@pytest.mark.parametrize("backend", ["torch", "gymnasium"])
def test_on_the_cpu_no_env_copies_its_steps_to_another_device(tmp_path, backend):
    from torchrl.envs import DeviceCastTransform

    cfg = compose_config([*SMALL, "num_seeds=2", "device=cpu", f"env.backend={backend}"])
    run = setup(cfg, tmp_path / "run", resume=False, member_seeds=None)
    for env in (run.collector.env, run.eval_env):
        assert not any(isinstance(t, DeviceCastTransform) for t in env.transform)
    run.collector.shutdown()


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cuda_without_cuda_is_one_line(tmp_path):
    proc = run_train(["device=cuda", f"hydra.run.dir={tmp_path}/run"], cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("config error: device=cuda: this machine has no CUDA device")
