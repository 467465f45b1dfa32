"""Many models in one process (nca_lab/stack.py): the stacked field, batched training and batched
evaluation give each model what it gets alone; the device switch."""

from dataclasses import replace

import pytest
import torch

from conftest import active_model
from nca_lab.device import resolve_device
from nca_lab.eval_config import EvalConfig
from nca_lab.evaluate import evaluate
from nca_lab.model_format import export_model_folder
from nca_lab.stack import ModelStack
from nca_lab.train import train, train_many
from nca_lab.train_config import TrainConfig


def _tiny(textures_dir, out, texture="bubbly_0101", seed=0, **kw) -> TrainConfig:
    # A fixed rollout length (8.0 .. 8.001 time units round to 8 steps), so a model trained in a
    # batch rolls out exactly what its lone run does.
    base = TrainConfig(
        image=str(textures_dir / f"{texture}.jpg"), out_dir=str(out), iterations=4, image_size=32, seed_size=32, pool_size=6, batch_size=2,
        reseed_every=2, rollout_min=8.0, rollout_max=8.001, loss_samples=64, checkpoint_every=2, progress=False, export=False, seed=seed, solver="heun",
    )
    return replace(base, **kw)


def _same(a, b) -> bool:
    return a.losses == b.losses and all(torch.equal(p, q) for p, q in zip(a.model.parameters(), b.model.parameters()))


@pytest.mark.parametrize("impl", ["fast", "autograd"])
def test_stacked_field_is_each_models_own_field_with_gradients(impl):
    models = [active_model(seed=s) for s in range(3)]
    x = torch.randn(6, 12, 16, 16) * 0.3
    stack = ModelStack(models, impl)
    x.requires_grad_(True)
    out = stack.field(x)
    (out * torch.linspace(-1, 1, out.numel()).view_as(out)).sum().backward()
    for k, m in enumerate(models):
        xk = x.detach()[2 * k : 2 * k + 2].clone().requires_grad_(True)
        ref = m.field_reference(xk)
        assert torch.allclose(out[2 * k : 2 * k + 2], ref, atol=1e-5)
        grads = [p.grad.clone() for p in m.parameters()]
        for p in m.parameters():
            p.grad = None
        (ref * torch.linspace(-1, 1, out.numel()).view_as(out)[2 * k : 2 * k + 2]).sum().backward()
        for g, p in zip(grads, m.parameters()):
            assert torch.allclose(g, p.grad, atol=1e-4), f"model {k}: gradient of {tuple(p.shape)}"
        assert torch.allclose(x.grad[2 * k : 2 * k + 2], xk.grad, atol=1e-5)


def test_stack_refuses_mixed_shapes_and_unknown_impls():
    from nca_lab.model import NCAConfig, NoiseNCA

    with pytest.raises(ValueError, match="different shapes"):
        ModelStack([NoiseNCA(), NoiseNCA(NCAConfig(hidden=32))])
    with pytest.raises(ValueError, match="unknown field implementation"):
        ModelStack([NoiseNCA()], "magic")


def test_models_trained_together_train_as_their_lone_runs_bit_for_bit(textures_dir, tmp_path):
    cfgs = [_tiny(textures_dir, tmp_path / "b" / t, t, seed) for t, seed in [("bubbly_0101", 0), ("dotted_0201", 3), ("banded_0037", 5)]]
    together = train_many(cfgs)
    for cfg, got in zip(cfgs, together):
        alone = train(replace(cfg, out_dir=cfg.out_dir + "-alone"))
        assert _same(alone, got), cfg.image
    assert len({tuple(r.losses) for r in together}) == 3, "each model has its own record"


def test_models_at_different_iterations_resume_together(textures_dir, tmp_path):
    a = _tiny(textures_dir, tmp_path / "a", "bubbly_0101", 0, iterations=6)
    b = _tiny(textures_dir, tmp_path / "b", "dotted_0201", 3, iterations=6)
    straight = [train(replace(c, out_dir=c.out_dir + "-straight")) for c in (a, b)]
    train(replace(a, iterations=2))  # a stopped at 2, b at 4
    train(replace(b, iterations=4))
    resumed = train_many([a, b], resume=True)
    assert all(_same(s, r) for s, r in zip(straight, resumed))


def test_models_trained_together_must_share_the_computation(textures_dir, tmp_path):
    a = _tiny(textures_dir, tmp_path / "a")
    with pytest.raises(ValueError, match="must share solver"):
        train_many([a, replace(a, out_dir=str(tmp_path / "b"), solver="rk4")])
    with pytest.raises(ValueError, match="distinct out_dir"):
        train_many([a, a])


def test_batched_evaluation_equals_one_model_at_a_time(textures_dir, tmp_path):
    paths = []
    for k, texture in enumerate(["bubbly_0101.jpg", "dotted_0201.jpg", "bubbly_0101.jpg"]):
        model = active_model(seed=k, scale=0.02 if k != 1 else 3.0)  # model 1 diverges
        paths.append(str(export_model_folder(model, tmp_path / f"m{k}", {"source": "test", "texture": texture, "solver": "euler", "dt": 1.0}).parent))
    base = EvalConfig(textures_dir=str(textures_dir), solvers=("euler", "heun"), dts=(1.0, 0.5), horizon=6.0, window=3.0, loss_every=1.0, runs=2, size=32, progress=False)
    together = evaluate(replace(base, models=paths, out=str(tmp_path / "together")))
    alone = [row for p in paths for row in evaluate(replace(base, models=[p], out=str(tmp_path / "alone" / p[-2:])))]
    assert len(together) == len(alone) == 3 * 2 * 2 * 2
    assert any(r["diverged"] for r in together) and not all(r["diverged"] for r in together)
    for t, a in zip(together, alone):
        assert {k: v for k, v in t.items() if k != "score"} == {k: v for k, v in a.items() if k != "score"}
        assert (t["score"] is None) == (a["score"] is None)
        if t["score"] is not None:  # one VGG pass over more images may round differently
            assert t["score"] == pytest.approx(a["score"], rel=1e-5)
    # The same evaluation batched one model per batch reproduces the one-at-a-time results exactly.
    single = evaluate(replace(base, models=paths, out=str(tmp_path / "single"), batch_cells=1))
    assert single == alone


def test_device_flag():
    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ValueError, match="unknown device"):
        resolve_device("tpu")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="no CUDA device"):
            resolve_device("cuda")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device: the CUDA path was not exercised")
def test_cuda_training_matches_the_cpu_run(textures_dir, tmp_path):
    # The documented tolerance (README, "Device"): losses within 1e-3 relative over a short run,
    # fp32 without TF32; every random draw is on the CPU, so only rounding differs.
    cpu = train(_tiny(textures_dir, tmp_path / "cpu", device="cpu"))
    cuda = train(_tiny(textures_dir, tmp_path / "cuda", device="cuda"))
    assert cuda.losses == pytest.approx(cpu.losses, rel=1e-3)
