"""The PyTorch reference of scripts/gpu/bench-wgsl.sh: the same field, sizes and solvers as
bench/gpu/wgsl-bench.ts, in PyTorch on CUDA (on the CPU, saying so, where CUDA is absent).

Run from the repository root with PYTHONPATH=tools/train_py. Prints Markdown: steps/s and the
fraction of the fp32 roofline per solver and size (ModelStack of the one model, its field as
on CUDA in training and evaluation, eager, torch.no_grad, TF32 off so the figures are fp32),
the ratio WGSL / PyTorch where --wgsl-json holds the WGSL rows, and PyTorch's own error on
this device against the golden fixtures.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import torch

from nca_lab.device import configure_tf32
from nca_lab.model_format import decode_f32, load_model_file
from nca_lab.stack import ModelStack
from nca_lab.tableaux import get_tableau

# The H100 SXM5's non-tensor fp32 peak, as in bench/gpu/roofline.ts: 132 SMs x 128 fp32 lanes
# x 2 FLOP x 1.98 GHz = 66.9 TFLOP/s (NVIDIA's H100 datasheet: 67 TFLOPS FP32, SXM).
H100_SXM_FP32_TFLOPS = 66.9
EVALS_PER_STEP = {"euler": 1, "heun": 2, "rk4": 4}
GOLDEN_TOLERANCE = 1e-4
GOLDEN_FOLDERS = ("golden", "golden-noise-nca")


def field_flops_per_cell(channels: int, hidden: int) -> int:
    """FLOP per cell of one field evaluation, counted as in bench/gpu/roofline.ts (12,192 for C 12, hidden 96)."""
    return 2 * 4 * channels * hidden + 2 * hidden * channels + 2 * hidden + 40 * channels


def sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def time_steps(stack: ModelStack, s: torch.Tensor, solver: str, budget_s: float, device: torch.device) -> tuple[int, float, torch.Tensor]:
    """One warm-up step, then chunks doubled until one takes an eighth of the budget, then timed chunks until it is spent."""
    tableau = get_tableau(solver)

    def run(n: int, s: torch.Tensor) -> tuple[float, torch.Tensor]:
        sync(device)
        t = time.perf_counter()
        for _ in range(n):
            s = stack.step(s, tableau, 1.0)
        sync(device)
        return time.perf_counter() - t, s

    _, s = run(1, s)
    chunk = 1
    while chunk < 1024:
        took, s = run(chunk, s)
        if took >= budget_s / 8:
            break
        chunk *= 2
    steps, t0 = 0, time.perf_counter()
    while True:
        _, s = run(chunk, s)
        steps += chunk
        if time.perf_counter() - t0 >= budget_s:
            break
    return steps, time.perf_counter() - t0, s


def golden_errors(fixtures: Path, device: torch.device) -> list[tuple[str, str, float]]:
    """PyTorch on this device against the golden states (written on the CPU by nca-fixtures)."""
    rows = []
    for folder in GOLDEN_FOLDERS:
        doc = json.loads((fixtures / folder / "golden.json").read_text())
        model, _ = load_model_file(fixtures / folder / doc["model"])
        model = model.to(device).eval()
        h, w, c = doc["height"], doc["width"], model.config.channels

        def spacing(v: float | dict, name: str) -> tuple[float | torch.Tensor, str]:
            if isinstance(v, (int, float)):
                return float(v), f"{v:g}"
            return torch.from_numpy(decode_f32(v["map"], [h, w], name).copy()).view(1, 1, h, w).to(device), "map"

        s0 = model.seed(doc["seed"], 1, h, w)
        initial = torch.from_numpy(decode_f32(doc["initial"], [1, c, h, w], "initial").copy()).to(device)
        rows.append((folder, "seeded initial state", (s0 - initial).abs().max().item()))
        for i, case in enumerate(doc["cases"]):
            dx, lx = spacing(case["dx"], f"cases[{i}].dx")
            dy, ly = spacing(case["dy"], f"cases[{i}].dy")
            angle, la = spacing(case.get("angle", 0.0), f"cases[{i}].angle")  # radians, omitted = 0
            s = s0
            for _ in range(case["steps"]):
                s = model.step(s, get_tableau(case["solver"]), case["dt"], dx, dy, angle=angle)
            want = torch.from_numpy(decode_f32(case["state"], [1, c, h, w], f"cases[{i}].state").copy()).to(device)
            err = (s - want).abs().max().item()
            title = f"{case['solver']} dt={case['dt']:g} steps={case['steps']} dx={lx} dy={ly}" + ("" if "angle" not in case else f" angle={la}")
            rows.append((folder, title, math.inf if math.isnan(err) else err))
    return rows


def fmt(x: float) -> str:
    return f"{x:.0f}" if x >= 100 else f"{x:.1f}" if x >= 10 else f"{x:.2f}"


def ms_per_step(steps_per_second: float) -> str:
    ms = 1000 / steps_per_second
    return f"{ms:.0f}" if ms >= 100 else f"{ms:.3g}"


def table(head: list[str], rows: list[list[str]], right: int) -> list[str]:
    align = ["---:" if i >= right else "---" for i in range(len(head))]
    return ["| " + " | ".join(r) + " |" for r in [head, align, *rows]]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fixtures", type=Path, default=Path("tests/fixtures"))
    p.add_argument("--model", type=Path, default=None, help="model.json or its folder (default FIXTURES/golden)")
    p.add_argument("--sizes", default="256,512,1024", help="comma or space separated grid sizes")
    p.add_argument("--peak-tflops", type=float, default=float(os.environ.get("NCA_PEAK_TFLOPS") or H100_SXM_FP32_TFLOPS))
    p.add_argument("--budget-s", type=float, default=1.5, help="timed seconds per solver and size")
    p.add_argument("--deadline-s", type=float, default=180, help="skip the cells left after this many seconds in all")
    p.add_argument("--device", choices=("auto", "cuda", "cpu"), default="auto", help="auto: CUDA when PyTorch sees it, else the CPU (saying so)")
    p.add_argument("--wgsl-json", type=Path, default=None, help="the WGSL rows (wgsl-bench --json) for a ratio column")
    p.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    p.add_argument("--skip-golden", action="store_true")
    args = p.parse_args(argv)
    if not args.peak_tflops > 0:
        p.error("--peak-tflops must be positive")
    sizes = [int(x) for x in args.sizes.replace(",", " ").split()]
    started = time.perf_counter()

    configure_tf32(False)
    cuda = torch.cuda.is_available()
    if args.device == "cuda" and not cuda:
        print(f"torch_reference: --device cuda, but PyTorch {torch.__version__} sees no CUDA device", file=sys.stderr)
        return 1
    device = torch.device("cuda" if args.device != "cpu" and cuda else "cpu")
    out = ["## PyTorch reference (nca_lab)", ""]
    if device.type == "cuda":
        props = torch.cuda.get_device_properties(device)
        out.append(f"- device: {props.name} ({props.multi_processor_count} SMs), CUDA {torch.version.cuda}, PyTorch {torch.__version__}")
    else:
        note = "CUDA is absent" if not cuda else "the CPU was asked for"
        out.append(f"- device: CPU ({note}: a CPU fallback, not a GPU reference; {torch.get_num_threads()} threads), PyTorch {torch.__version__}")
        print(f"torch_reference: {note}; running on the CPU as a fallback", file=sys.stderr)

    wgsl: dict[tuple[str, int], float] = {}
    if args.wgsl_json and args.wgsl_json.exists():
        for r in json.loads(args.wgsl_json.read_text())["rows"]:
            wgsl[(r["solver"], r["size"])] = r["stepsPerSecond"]

    rows_json = []
    with torch.no_grad():
        if not args.skip_golden:
            errors = golden_errors(args.fixtures, device)
            worst = max(e for _, _, e in errors)
            bad = [r for r in errors if not r[2] <= GOLDEN_TOLERANCE]
            verdict = f"{'FAIL' if bad else 'PASS'}: {len(errors) - len(bad)}/{len(errors)} cases within 1e-4, max abs error {worst:.2e}"
            print(f"torch golden: {verdict}", file=sys.stderr)
            out += ["", "### PyTorch on this device against the golden fixtures (tolerance 1e-4)", "", f"**{verdict}**"]
            if bad:
                out += ["", *table(["set", "case", "max abs error"], [[a, b, f"{e:.2e}"] for a, b, e in bad], 2)]

        model, _ = load_model_file(args.model or args.fixtures / "golden")
        model = model.to(device).eval()
        stack = ModelStack([model])
        c, hidden = model.config.channels, model.config.hidden
        flops_cell = field_flops_per_cell(c, hidden)
        table_rows, skipped = [], []
        for size in sizes:
            for solver in EVALS_PER_STEP:
                if time.perf_counter() - started > args.deadline_s:
                    skipped.append(f"{solver}@{size}")
                    continue
                s = model.seed(0, 1, size, size).contiguous(memory_format=torch.channels_last)
                steps, seconds, s = time_steps(stack, s, solver, args.budget_s, device)
                sps = steps / seconds
                flops = sps * EVALS_PER_STEP[solver] * size * size * flops_cell
                frac = flops / (args.peak_tflops * 1e12)
                finite = bool(torch.isfinite(s).all().item())
                print(f"  torch {solver:5} {size:5}  {fmt(sps)} steps/s  {100 * frac:.3g}% of peak", file=sys.stderr)
                ratio = f"{wgsl[(solver, size)] / sps:.2f}" if (solver, size) in wgsl else "-"
                table_rows.append([solver, str(size), fmt(sps), ms_per_step(sps), fmt(flops / 1e9), f"{100 * frac:.3g}", f"{steps}{'' if finite else ' (diverged)'}", ratio])
                rows_json.append({"solver": solver, "size": size, "steps": steps, "seconds": seconds, "stepsPerSecond": sps, "fractionOfPeak": frac, "finite": finite})

    out += [
        "",
        "### Steps per second",
        "",
        f"ModelStack (field '{stack.field_impl}'), dt 1, fp32 (TF32 off), eager under torch.no_grad; {flops_cell} FLOP per cell per field evaluation; "
        f"fp32 peak {args.peak_tflops:g} TFLOP/s; {args.budget_s:g} s timed per cell after a warm-up.",
        "",
        *table(["solver", "size", "steps/s", "ms/step", "field GFLOP/s", "% of fp32 peak", "timed steps", "WGSL / PyTorch"], table_rows, 2),
    ]
    if skipped:
        out += ["", f"Skipped after the {args.deadline_s:g} s deadline: {', '.join(skipped)}."]
    print("\n".join(out))
    if args.json:
        args.json.write_text(json.dumps({"device": str(device), "rows": rows_json, "skipped": skipped}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
