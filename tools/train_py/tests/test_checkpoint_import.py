"""Importers: every accepted checkpoint format, and no file's code ever running."""

import json
import pickle
import random
import subprocess
import sys
import zipfile
from dataclasses import asdict

import numpy as np
import pytest
import torch

from nca_lab.checkpoint_import import CheckpointError, load_any_model, solver_from_name
from nca_lab.model_format import export_model_folder
from nca_lab.safe_load import load_checkpoint
from conftest import REPO, active_model

BUNDLED = sorted((REPO / "training" / "bundled").glob("*/checkpoint.pt"))


class Payload:
    """Unpickling this creates `marker`: what a malicious checkpoint would do."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_the_payload_is_live(tmp_path):
    # Plain pickle runs it, so the refusals below are not vacuous.
    pickle.loads(pickle.dumps(Payload(tmp_path / "ran")))
    assert (tmp_path / "ran").exists()


def official_weights(noise_level=None, channels=12, hidden=96):
    """An official Noise-NCA weights.pt state dict: the convs, the filters buffer, the noise level."""
    torch.manual_seed(3)
    w1 = torch.nn.Conv2d(4 * channels, hidden, 1)
    w2 = torch.nn.Conv2d(hidden, channels, 1, bias=False)
    sd = {"w1.weight": w1.weight.data, "w1.bias": w1.bias.data, "w2.weight": w2.weight.data * 0.1, "filters": torch.zeros(5, 3, 3)}
    if noise_level is not None:
        sd["noise_level"] = torch.tensor([noise_level])
    return sd


def _retag_as_cuda(path):
    """Rewrite a CPU-saved file's storage locations to cuda:0, as a file saved on a GPU has them.
    Pickles hold no offsets, so swapping the BINUNICODE string keeps the pickle valid."""
    with zipfile.ZipFile(path) as z:
        records = {n: z.read(n) for n in z.namelist()}
    name = next(n for n in records if n.endswith("/data.pkl"))
    cpu, cuda = b"X\x03\x00\x00\x00cpu", b"X\x06\x00\x00\x00cuda:0"
    assert cpu in records[name]
    records[name] = records[name].replace(cpu, cuda)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as z:
        for n, data in records.items():
            z.writestr(n, data)


@pytest.fixture
def notebook_class(monkeypatch):
    """The notebook's class: defined in __main__, as the seed paper's notebook had it."""

    class NoiseNCA(torch.nn.Module):
        def __init__(self, noise_as_buffer=True):
            super().__init__()
            self.w1 = torch.nn.Conv2d(48, 96, 1)
            self.w2 = torch.nn.Conv2d(96, 12, 1, bias=False)
            torch.nn.init.normal_(self.w2.weight, 0.0, 0.02)
            if noise_as_buffer:
                self.register_buffer("noise_level", torch.tensor([0.5]))
            else:
                self.noise_level = 0.5

    NoiseNCA.__module__, NoiseNCA.__qualname__ = "__main__", "NoiseNCA"
    monkeypatch.setattr(sys.modules["__main__"], "NoiseNCA", NoiseNCA, raising=False)  # pickle checks it resolves
    return NoiseNCA


# --- our own training checkpoints ---------------------------------------------------------------


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.parent.name)
def test_bundled_training_checkpoints_load_weights_only(path):
    state = load_checkpoint(path)
    np.random.set_state(state["rng"]["numpy"])  # the allow-listed numpy RNG state is usable
    random.setstate(state["rng"]["python"])
    model, meta = load_any_model(path)
    assert meta["source"] == "nca-train" and meta["solver"] == state["config"]["solver"]
    assert torch.equal(model.w1.weight, state["model"]["w1.weight"])


def test_a_fresh_training_checkpoint_round_trips(tmp_path):
    from nca_lab.train_config import TrainConfig

    model = active_model()
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    sched = torch.optim.lr_scheduler.MultiStepLR(opt, [10, 20], 0.3)
    model.w1.weight.sum().backward()
    opt.step()
    sched.step()
    saved = {
        "config": asdict(TrainConfig(solver="heun")),
        "model": model.state_dict(),
        "optimizer": opt.state_dict(),
        "scheduler": sched.state_dict(),
        "texture_losses": [1.0, 0.5],
        "seconds": 1.0,
        "rng": {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()},
    }
    torch.save(saved, tmp_path / "checkpoint.pt")
    back = load_checkpoint(tmp_path / "checkpoint.pt")
    assert back["scheduler"] == saved["scheduler"] and back["rng"]["python"] == saved["rng"]["python"]
    assert np.array_equal(back["rng"]["numpy"][1], saved["rng"]["numpy"][1])
    assert load_any_model(tmp_path / "checkpoint.pt")[1]["solver"] == "heun"


# --- refusing code ------------------------------------------------------------------------------


def test_a_pickle_payload_is_refused_and_never_runs(tmp_path):
    path = tmp_path / "evil.pt"
    torch.save({**official_weights(1.0), "extra": Payload(tmp_path / "pwned")}, path)
    with pytest.raises(CheckpointError, match=r"refers to (io|builtins)\.open, which a checkpoint may not load"):
        load_any_model(path)
    assert not (tmp_path / "pwned").exists()


class NestedLoad:
    """Unpickling this calls torch.storage._load_from_bytes, PyTorch's own torch.load(weights_only=False)
    of the bytes inside: here a checkpoint holding the payload."""

    def __init__(self, inner: bytes):
        self.inner = inner

    def __reduce__(self):
        return (torch.storage._load_from_bytes, (self.inner,))


def test_a_checkpoint_reaching_torchs_own_unsafe_load_is_refused(tmp_path):
    inner = tmp_path / "inner.pt"
    torch.save(Payload(tmp_path / "pwned"), inner)
    path = tmp_path / "nested.pt"
    torch.save({**official_weights(1.0), "extra": NestedLoad(inner.read_bytes())}, path)
    with pytest.raises(CheckpointError, match=r"refers to torch\.storage\._load_from_bytes, which a checkpoint may not load"):
        load_any_model(path)
    assert not (tmp_path / "pwned").exists()
    torch.load(path, weights_only=False)  # the nested load is live: unrestricted, it runs the payload
    assert (tmp_path / "pwned").exists()


def test_a_payload_inside_a_whole_module_file_is_refused(tmp_path, notebook_class):
    model = notebook_class()
    model.extra = Payload(tmp_path / "pwned")
    torch.save(model, tmp_path / "evil_module.pt")
    with pytest.raises(CheckpointError, match=r"refers to (io|builtins)\.open, which a whole-module file may not load"):
        load_any_model(tmp_path / "evil_module.pt")
    assert not (tmp_path / "pwned").exists()


def test_the_cli_prints_one_line_and_exits_2(tmp_path):
    path = tmp_path / "evil.pt"
    torch.save(Payload(tmp_path / "pwned"), path)
    r = subprocess.run([sys.executable, "-c", "from nca_lab.cli.export import main; main()", str(path), "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and ".open" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "pwned").exists() and not (tmp_path / "out").exists()


# --- official Noise-NCA weights.pt --------------------------------------------------------------


def test_official_weights_carry_their_noise_level(tmp_path):
    path = tmp_path / "weights.pt"
    torch.save(official_weights(0.25), path)
    model, meta = load_any_model(path)
    assert model.config.noise_level == 0.25 and meta["format"] == "state dict"
    assert torch.equal(model.w1.weight, official_weights()["w1.weight"])
    assert load_any_model(path, noise_level=2.0)[0].config.noise_level == 2.0  # the flag overrides


def test_a_bad_recorded_noise_level_is_refused(tmp_path):
    torch.save({**official_weights(), "noise_level": torch.tensor([0.5, 1.0])}, tmp_path / "two.pt")
    with pytest.raises(CheckpointError, match="noise_level must be one finite number"):
        load_any_model(tmp_path / "two.pt")


def test_weights_saved_on_cuda_load_onto_the_requested_device(tmp_path):
    path = tmp_path / "weights.pt"
    torch.save(official_weights(0.5), path)
    _retag_as_cuda(path)
    if not torch.cuda.is_available():  # the rewrite worked: a plain load wants the GPU
        with pytest.raises(RuntimeError, match="CUDA"):
            torch.load(path, weights_only=True)
    for device in ("cpu", torch.device("cpu")):
        model, _ = load_any_model(path, device=device)
        assert model.w1.weight.device.type == "cpu"
        assert torch.equal(model.w1.weight, official_weights()["w1.weight"])


def test_bad_devices_are_clear_errors(tmp_path):
    torch.save(official_weights(0.5), tmp_path / "weights.pt")
    with pytest.raises(CheckpointError, match="bad device"):
        load_any_model(tmp_path / "weights.pt", device="tpu7")
    if not torch.cuda.is_available():
        with pytest.raises(CheckpointError, match="CUDA is not available"):
            load_any_model(tmp_path / "weights.pt", device="cuda")


# --- the seed paper notebook's whole-module files ----------------------------------------------


@pytest.mark.parametrize("noise_as_buffer", [True, False], ids=["buffer", "attribute"])
def test_whole_module_files_are_read_without_their_class(tmp_path, notebook_class, noise_as_buffer):
    saved = notebook_class(noise_as_buffer)
    torch.save(saved, tmp_path / "notebook.pt")
    model, meta = load_any_model(tmp_path / "notebook.pt")
    assert meta["format"] == "whole module" and model.config.noise_level == 0.5
    assert torch.equal(model.w1.weight, saved.w1.weight) and torch.equal(model.w1.bias, saved.w1.bias)
    assert torch.equal(model.w2.weight, saved.w2.weight)


def test_a_cuda_saved_whole_module_file_loads_on_the_cpu(tmp_path, notebook_class):
    saved = notebook_class()
    torch.save(saved, tmp_path / "notebook.pt")
    _retag_as_cuda(tmp_path / "notebook.pt")
    model, _ = load_any_model(tmp_path / "notebook.pt", device="cpu")
    assert torch.equal(model.w2.weight, saved.w2.weight)


def test_whole_module_files_of_other_classes_are_refused(tmp_path, monkeypatch):
    class OtherNet(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.w1 = torch.nn.Conv2d(48, 96, 1)

    OtherNet.__module__, OtherNet.__qualname__ = "__main__", "OtherNet"
    monkeypatch.setattr(sys.modules["__main__"], "OtherNet", OtherNet, raising=False)
    torch.save(OtherNet(), tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match=r"refers to __main__\.OtherNet"):
        load_any_model(tmp_path / "other.pt", noise_level=1.0)


def test_a_notebook_module_with_other_layers_is_refused(tmp_path, notebook_class):
    saved = notebook_class()
    saved.w2 = torch.nn.Linear(96, 12, bias=False)
    torch.save(saved, tmp_path / "linear.pt")
    with pytest.raises(CheckpointError, match=r"torch\.nn\.modules\.linear\.Linear"):
        load_any_model(tmp_path / "linear.pt")


# --- the training solver of imports ------------------------------------------------------------


@pytest.mark.parametrize(
    "pattern,stem,solver",
    [("{solver}_{index}", "rk4_3", "rk4"), ("{texture}-{solver}", "bubbly_0101-heun", "heun"), ("nca_{solver}", "nca_ssprk3", "ssprk3")],
)
def test_solver_from_name(pattern, stem, solver):
    assert solver_from_name(pattern, stem) == solver


@pytest.mark.parametrize(
    "pattern,stem,match",
    [
        ("{solver}_{index}", "rk5_3", "names solver 'rk5'.*unknown"),
        ("{solver}_{index}", "rk4", "does not match"),
        ("{index}", "3", "must contain {solver}"),
        ("{solver}_{solver}", "rk4_rk4", "distinct names"),
    ],
)
def test_solver_from_name_errors(pattern, stem, match):
    with pytest.raises(CheckpointError, match=match):
        solver_from_name(pattern, stem)


def test_imports_record_where_their_solver_came_from(tmp_path):
    path = tmp_path / "rk4_3.pt"
    torch.save(official_weights(1.0), path)
    assert {k: load_any_model(path)[1][k] for k in ("solver", "solver_source")} == {"solver": "euler", "solver_source": "default"}
    assert {k: load_any_model(path, solver="heun")[1][k] for k in ("solver", "solver_source")} == {"solver": "heun", "solver_source": "flag"}
    meta = load_any_model(path, solver_pattern="{solver}_{index}")[1]
    assert (meta["solver"], meta["solver_source"]) == ("rk4", "file name")
    with pytest.raises(CheckpointError, match="unknown solver 'rk5'"):
        load_any_model(path, solver="rk5")


def test_files_that_record_their_solver_keep_it(tmp_path):
    folder = export_model_folder(active_model(), tmp_path / "m", {"source": "test", "solver": "rk4", "dt": 1.0}).parent
    assert load_any_model(folder, solver="rk4", solver_pattern="{solver}_{index}")[1]["solver"] == "rk4"
    with pytest.raises(CheckpointError, match="records training solver 'rk4'; --solver 'euler' contradicts it"):
        load_any_model(folder, solver="euler")


def test_an_unlabelled_exported_import_can_be_labelled_later(tmp_path):
    torch.save(official_weights(1.0), tmp_path / "weights.pt")
    model, meta = load_any_model(tmp_path / "weights.pt")
    folder = export_model_folder(model, tmp_path / "rk4_3", meta).parent
    assert load_any_model(folder)[1]["solver_source"] == "default"
    meta = load_any_model(folder / "model.json", solver_pattern="{solver}_{index}")[1]
    assert (meta["solver"], meta["solver_source"]) == ("rk4", "file name")
    assert load_any_model(folder, solver="heun")[1]["solver"] == "heun"


def _run(module, *args):
    return subprocess.run([sys.executable, "-c", f"from nca_lab.cli.{module} import main; main()", *args], capture_output=True, text=True)


def test_export_and_eval_take_the_solver_pattern(tmp_path, textures_dir):
    path = tmp_path / "rk4_3.pt"
    torch.save(official_weights(1.0), path)
    r = _run("export", str(path), "--out", str(tmp_path / "out"), "--solver-pattern", "{solver}_{index}")
    assert r.returncode == 0, r.stderr
    training = json.loads((tmp_path / "out/model.json").read_text())["training"]
    assert (training["solver"], training["solver_source"]) == ("rk4", "file name")
    torch.save(official_weights(1.0), tmp_path / "rk5_1.pt")
    r = _run("export", str(tmp_path / "rk5_1.pt"), "--out", str(tmp_path / "bad"), "--solver-pattern", "{solver}_{index}")
    assert r.returncode == 2 and "names solver 'rk5'" in r.stderr and not (tmp_path / "bad").exists()
    r = _run("evaluate", str(path), "--train-solver", "ssprk3", "--texture", "bubbly_0101.jpg", "--textures-dir", str(textures_dir), "--out", str(tmp_path / "ev"),
             "--solvers", "euler", "--dts", "1.0", "--horizon", "2", "--window", "1", "--loss-every", "1", "--runs", "1", "--size", "32", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert [row["train_solver"] for row in json.loads((tmp_path / "ev/results.json").read_text())] == ["ssprk3"]
