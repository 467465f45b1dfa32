"""Golden fixtures for the TypeScript engines (tests/fixtures/README.md): the constants contract,
the tableaux, noise test vectors, and PyTorch states after k steps of every solver at several dt
and grid spacings, for the default Laplacian split (golden/) and, at dx != dy where it differs,
the noise-nca one. The adaptive solvers apart (adaptive.json: the embedded pairs and the
controller; golden-adaptive/: a shipped model grown by bs3 and dopri5 for a few accepted steps,
with every attempt's dt and error norm), so the fixed-step files stay as they are. A few golden/
cases turn the perception (an angle, or an alignment's angle map), and alignment.json holds
alignment.perception_angles on small grids, for src/engine/alignment.ts. golden-blend/ holds two models
and rollouts of their blended field (nca_lab/blend.py) at a scalar amount and at per-cell maps."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import torch

from .alignment import ALIGNMENTS, MAX_ROTATION_DEGREES, perception_angles
from .blend import blended_field, blended_rollout
from .eval_config import DEFAULT_DIVERGENCE_BOUND
from .model import FILTER_NAMES, LAPLACIAN_SPLITS, MODEL_LIMITS, NCAConfig, NoiseNCA, perception_stencils, raw_stencils
from .model_format import encode_f32, export_model_folder
from .noise import pcg_hash, seeded_state_numpy
from .solvers import LAND_STRETCH, AdaptiveIntegrator, Controller
from .tableaux import EMBEDDED_PAIRS, TABLEAUX

GOLDEN_HEIGHT, GOLDEN_WIDTH = 24, 32  # not square, so a transposed index shows
GOLDEN_SEED = 7
GOLDEN_STEPS = 8
GOLDEN_DTS = (1.0, 0.5, 0.1)
PCG_INPUTS = [0, 1, 2, 3, 255, 256, 12345, 2**31 - 1, 2**31, 2**32 - 2, 2**32 - 1, 747796405, 2891336453]
NOISE_CASES = [(0, 4, 5, 12, 1.0), (2**32 - 1, 3, 7, 3, 0.37), (42, 16, 16, 12, 1.0), (123456789, 9, 11, 16, 2.5)]
# (solver, dt, dx, dy) with dx != dy, where the Laplacian splits differ; "map" is a per-pixel map.
ANISOTROPIC = [("euler", 0.5, 1.0, 2.0), ("rk4", 0.5, 1.5, 0.75), ("heun", 0.5, "map", "map"), ("rk4", 1.0, "map", "map")]
# (solver, dt, dx, dy, angle) with the perception turned: angle in radians, or (alignment, rotation
# in degrees) for perception_angles' map on the golden grid; "map" spacings as above.
ROTATED = [("rk4", 1.0, 1.0, 1.0, 0.7), ("euler", 0.5, 1.0, 1.0, ("polar", 30.0)), ("heun", 0.5, "map", 1.0, ("bipolar", -135.0))]
# The training block of every fixture model.json: made by nca-fixtures, not trained.
FIXTURE_TRAINING = {"source": "nca-fixtures", "texture": None, "solver": "euler", "dt": 1.0, "iterations": None, "final_loss": None}
# folder -> (Laplacian split, cases): one model per split, same weights.
GOLDEN_SETS = {
    "golden": ("separable", [(name, dt, 1.0, 1.0) for name in TABLEAUX for dt in GOLDEN_DTS] + ANISOTROPIC + ROTATED),
    "golden-noise-nca": ("noise-nca", ANISOTROPIC),
}


# The adaptive golden rollout: a shipped model (tracked in git), copied into golden-adaptive/ so the
# fixture stands alone; grown on the golden grid from the golden seed for ADAPTIVE_ACCEPTED accepted steps.
ADAPTIVE_MODEL = Path(__file__).resolve().parents[3] / "public" / "models" / "bubbly_0101-rk4"
ADAPTIVE_ACCEPTED = 8
# (solver, rtol, atol, first dt): None lets the controller choose the first step (initial_dt); the
# forced 2.0 is too large, so that case starts with rejected steps.
ADAPTIVE_CASES = [("bs3", 1e-3, 1e-6, None), ("dopri5", 1e-3, 1e-6, None), ("dopri5", 1e-4, 1e-6, 2.0)]


def adaptive_constants() -> dict:
    """adaptive.json: the embedded pairs (exact rationals rounded to float64) and the controller."""
    c = Controller()
    return {
        "version": 1,
        "pairs": {name: p.to_json() for name, p in EMBEDDED_PAIRS.items()},
        "controller": {
            "norm": "rms",  # sqrt(mean over cells and channels of (error / (atol + rtol * max(|y0|, |y1|)))^2), accept <= 1
            "safety": c.safety, "fac_min": c.fac_min, "fac_max": c.fac_max, "beta": c.beta,
            "rtol": c.rtol, "atol": c.atol, "dt_min": c.dt_min, "dt_max": c.dt_max, "land_stretch": LAND_STRETCH,
        },
    }  # fmt: skip


def adaptive_cases(model: NoiseNCA, initial: torch.Tensor) -> list[dict]:
    """Every case's attempts, grouped by accepted step: [{t, dt, error, rejected: [{dt, error}], mean, abs_mean}],
    the first dt, the field evaluations, and the state after the last accepted step."""
    cases = []
    for solver, rtol, atol, first in ADAPTIVE_CASES:
        ctrl = Controller(rtol=rtol, atol=atol)
        with torch.no_grad():
            integ = AdaptiveIntegrator(lambda _g: (lambda _t, y: model.field(y)), initial, EMBEDDED_PAIRS[solver], ctrl, first_dt=first)
            first_dt = float(integ.dt[0])
            steps, rejected = [], []
            while int(integ.accepted[0]) < ADAPTIVE_ACCEPTED:
                a = integ.attempt()
                entry = {"dt": float(a.dt[0]), "error": float(a.error[0])}
                if not bool(a.accepted[0]):
                    rejected.append(entry)
                    continue
                y = integ.y.double()
                steps.append({"t": float(integ.t[0]), **entry, "rejected": rejected, "mean": float(y.mean()), "abs_mean": float(y.abs().mean())})
                rejected = []
        cases.append({
            "solver": solver, "rtol": rtol, "atol": atol, "first_dt": first_dt, "first_dt_given": first is not None,
            "steps": steps, "evaluations": integ.evaluations, "state": encode_f32(integ.y[0].contiguous()),
        })  # fmt: skip
    return cases


def golden_header(model: NoiseNCA, initial: torch.Tensor) -> dict:
    """What every golden.json states of its grid and start: the golden grid and seed, the noise level and the seeded state."""
    return {"height": GOLDEN_HEIGHT, "width": GOLDEN_WIDTH, "seed": GOLDEN_SEED, "noise_level": model.config.noise_level, "initial": encode_f32(initial[0])}


def write_adaptive_fixtures(out: str | Path, source: Path = ADAPTIVE_MODEL) -> list[Path]:
    """adaptive.json and golden-adaptive/ (model.json and field.onnx copied from source, golden.json)."""
    from .checkpoint_import import load_any_model

    out = Path(out)
    folder = out / "golden-adaptive"
    folder.mkdir(parents=True, exist_ok=True)
    written = [_write(out / "adaptive.json", adaptive_constants())]
    for name in ("model.json", "field.onnx"):
        if (source / name).resolve() != (folder / name).resolve():
            shutil.copyfile(source / name, folder / name)
        written.append(folder / name)
    model, _ = load_any_model(str(folder / "model.json"), device="cpu")
    model.eval()
    initial = model.seed(GOLDEN_SEED, 1, GOLDEN_HEIGHT, GOLDEN_WIDTH)
    golden = {
        "version": 1,
        "model": "model.json",
        "source": f"public/models/{source.name}",
        **golden_header(model, initial),
        "cases": adaptive_cases(model, initial),
    }
    written.insert(1, _write(folder / "golden.json", golden))
    return written


def constants() -> dict:
    """The numbers both sides must agree on (constants.json): each test suite checks its own
    definitions against this file instead of copying them."""
    raw = {split: raw_stencils(split) for split in LAPLACIAN_SPLITS}
    grid = lambda t: t.tolist()  # noqa: E731
    return {
        "version": 1,
        "divergence_bound": DEFAULT_DIVERGENCE_BOUND,
        # channels and hidden: inclusive ranges; noise_level: (lo, hi].
        "model_limits": {name: list(limits) for name, limits in MODEL_LIMITS.items()},
        "default_laplacian_split": NCAConfig.laplacian_split,
        "filters": list(FILTER_NAMES),
        # The four 3x3 stencils at dx = dy = 1 (row = y downwards, cross-correlation).
        "stencils": dict(zip(FILTER_NAMES, (grid(k) for k in perception_stencils(1.0, 1.0)))),
        "laplacian_splits": {split: {"lap_x": grid(r[3]), "lap_y": grid(r[4])} for split, r in raw.items()},
        "solvers": list(TABLEAUX),  # tableau order (the demo's picker lists a texture's models in it)
        "tableaux": {name: t.to_json() for name, t in TABLEAUX.items()},
    }


def golden_model(laplacian_split: str = "separable") -> NoiseNCA:
    """Deterministic non-zero weights: a zero W2 (the trained init) would make every step trivial."""
    gen = torch.Generator().manual_seed(20240607)
    model = NoiseNCA(NCAConfig(12, 96, 1.0, laplacian_split))
    with torch.no_grad():
        model.w1.weight.copy_(torch.randn(model.w1.weight.shape, generator=gen) * 0.05)
        model.w1.bias.copy_(torch.randn(model.w1.bias.shape, generator=gen) * 0.02)
        model.w2.weight.copy_(torch.randn(model.w2.weight.shape, generator=gen) * 0.012)
    return model


def _spacing_map(scale: float, phase: float) -> torch.Tensor:
    """A smooth per-pixel spacing map in [0.75, 1.25] * scale, shape [1, 1, H, W]."""
    y, x = torch.meshgrid(torch.arange(GOLDEN_HEIGHT, dtype=torch.float32), torch.arange(GOLDEN_WIDTH, dtype=torch.float32), indexing="ij")
    return (scale * (1.0 + 0.25 * torch.sin(2 * np.pi * x / GOLDEN_WIDTH + phase) * torch.cos(2 * np.pi * y / GOLDEN_HEIGHT)))[None, None]


def golden_angle(angle: float | tuple[str, float]) -> float | torch.Tensor:
    """A ROTATED case's angle: radians as given, or perception_angles' map [1, 1, H, W] on the golden grid."""
    if isinstance(angle, tuple):
        return perception_angles(angle[0], angle[1], GOLDEN_HEIGHT, GOLDEN_WIDTH)[None, None]
    return angle


def golden_cases(model: NoiseNCA, initial: torch.Tensor, settings: list[tuple]) -> list[dict]:
    cases = []
    for solver, dt, dx, dy, *angle in settings:
        dx_t = _spacing_map(1.0, 0.0) if dx == "map" else dx
        dy_t = _spacing_map(1.5, 1.0) if dy == "map" else dy
        angle_t = golden_angle(angle[0]) if angle else 0.0
        with torch.no_grad():
            s = model.rollout(initial, TABLEAUX[solver], dt, GOLDEN_STEPS, dx=dx_t, dy=dy_t, angle=angle_t)
        enc = lambda v: {"map": encode_f32(v[0, 0])} if torch.is_tensor(v) else v  # noqa: E731
        case = {"solver": solver, "dt": dt, "steps": GOLDEN_STEPS, "dx": enc(dx_t), "dy": enc(dy_t)}
        if angle:  # omitted means 0: the cases of before the angle stay as they were
            case["angle"] = enc(angle_t)
        cases.append({**case, "state": encode_f32(s[0].contiguous())})
    return cases


# alignment.json: perception_angles on small grids, odd and non-square ones included; (5, 6) puts
# both bipolar poles on cell centres, (5, 7) and (9, 9) the polar centre.
ALIGNMENT_GRIDS = [(5, 7), (6, 8), (9, 9), (5, 6)]  # (height, width)
ALIGNMENT_ROTATIONS = [0.0, 30.0, -135.0]


def alignment_cases() -> dict:
    cases = []
    for alignment in ALIGNMENTS:
        for h, w in ALIGNMENT_GRIDS:
            for deg in ALIGNMENT_ROTATIONS:
                a = perception_angles(alignment, deg, h, w)
                angle = {"map": encode_f32(a)} if torch.is_tensor(a) else a
                cases.append({"alignment": alignment, "rotation_degrees": deg, "height": h, "width": w, "angle": angle})
    return {"version": 1, "alignments": list(ALIGNMENTS), "max_rotation_degrees": MAX_ROTATION_DEGREES, "cases": cases}


def write_fixtures(out: str | Path) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = [_write(out / "constants.json", constants())]

    tableaux = {"version": 1, "tableaux": {name: t.to_json() for name, t in TABLEAUX.items()}}
    written.append(_write(out / "tableaux.json", tableaux))

    pcg = [[v, int(pcg_hash(np.uint32(v)))] for v in PCG_INPUTS]
    states = [
        {"seed": seed, "height": h, "width": w, "channels": c, "noise_level": nl, "state": encode_f32(seeded_state_numpy(seed, c, h, w, nl))}
        for seed, h, w, c, nl in NOISE_CASES
    ]
    written.append(_write(out / "noise_vectors.json", {"version": 1, "pcg": pcg, "states": states}))
    written.append(_write(out / "alignment.json", alignment_cases()))

    for folder, (split, settings) in GOLDEN_SETS.items():
        written += _write_golden(out / folder, golden_model(split), settings)
    written += write_blend_fixtures(out / "golden-blend")
    return written + write_adaptive_fixtures(out)


def _write_golden(folder: Path, model: NoiseNCA, settings: list[tuple]) -> list[Path]:
    """model.json, field.onnx and golden.json (the states after each setting) in folder."""
    export_model_folder(model, folder, FIXTURE_TRAINING, name=folder.name)
    initial = model.seed(GOLDEN_SEED, 1, GOLDEN_HEIGHT, GOLDEN_WIDTH)
    with torch.no_grad():
        field = model.field(initial).contiguous()
    golden = {
        "version": 1,
        "model": "model.json",
        **golden_header(model, initial),
        "field": encode_f32(field[0]),
        "cases": golden_cases(model, initial, settings),
    }
    return [_write(folder / "golden.json", golden), folder / "model.json", folder / "field.onnx"]


# The blend's partner: other weights and another hidden width (the WebGPU engine then runs two
# field pipelines), same channels. (solver, dt, amount, dx): amount a number or the name of a map.
BLEND_PARTNER_HIDDEN = 48
BLEND_CASES = [("euler", 1.0, 0.5, 1.0), ("heun", 0.5, 1.0, 1.0), ("rk4", 0.5, "disc", 1.0), ("heun", 0.5, "ramp", 1.5)]


def blend_partner() -> NoiseNCA:
    gen = torch.Generator().manual_seed(20261222)
    model = NoiseNCA(NCAConfig(12, BLEND_PARTNER_HIDDEN, 1.0, "separable"))
    with torch.no_grad():
        model.w1.weight.copy_(torch.randn(model.w1.weight.shape, generator=gen) * 0.06)
        model.w1.bias.copy_(torch.randn(model.w1.bias.shape, generator=gen) * 0.02)
        model.w2.weight.copy_(torch.randn(model.w2.weight.shape, generator=gen) * 0.015)
    return model


def blend_amount_map(name: str) -> torch.Tensor:
    """A per-cell amount [1, 1, H, W] on the golden grid: 'disc', 1 in a disc of radius 6 and 0
    elsewhere (what the brush paints); 'ramp', rising smoothly from 0 at the left to 1 at the right."""
    y, x = torch.meshgrid(torch.arange(GOLDEN_HEIGHT, dtype=torch.float32), torch.arange(GOLDEN_WIDTH, dtype=torch.float32), indexing="ij")
    if name == "disc":
        a = (((x - 10) ** 2 + (y - 12) ** 2) <= 36).float()
    elif name == "ramp":
        a = x / (GOLDEN_WIDTH - 1)
    else:
        raise ValueError(f"unknown amount map {name!r}")
    return a[None, None]


def write_blend_fixtures(folder: Path) -> list[Path]:
    """first/ and second/ (model.json, field.onnx) and golden.json: the blended field at a = 0.5 and
    the state after each case's steps from the golden seed."""
    first, second = golden_model("separable"), blend_partner()
    written = []
    for name, model in (("first", first), ("second", second)):
        export_model_folder(model, folder / name, FIXTURE_TRAINING, name=f"golden-blend-{name}")
        written += [folder / name / "model.json", folder / name / "field.onnx"]
    initial = first.seed(GOLDEN_SEED, 1, GOLDEN_HEIGHT, GOLDEN_WIDTH)
    cases = []
    for solver, dt, amount, dx in BLEND_CASES:
        a = blend_amount_map(amount) if isinstance(amount, str) else amount
        with torch.no_grad():
            s = blended_rollout(first, second, a, initial, TABLEAUX[solver], dt, GOLDEN_STEPS, dx=dx)
        encoded = {"map": encode_f32(a[0, 0])} if torch.is_tensor(a) else a
        cases.append({"solver": solver, "dt": dt, "steps": GOLDEN_STEPS, "amount": encoded, "dx": dx, "dy": 1.0, "state": encode_f32(s[0].contiguous())})
    with torch.no_grad():
        field = blended_field(first, second, 0.5, initial).contiguous()
    golden = {
        "version": 1,
        "first": "first/model.json",
        "second": "second/model.json",
        **golden_header(first, initial),
        "field_half": encode_f32(field[0]),
        "cases": cases,
    }
    folder.mkdir(parents=True, exist_ok=True)
    return [_write(folder / "golden.json", golden), *written]


def _write(path: Path, doc: dict) -> Path:
    path.write_text(json.dumps(doc, indent=1) + "\n")
    return path
