"""nca-export: write a browser model folder (model.json, field.onnx, target.png) from an nca-train
checkpoint, a Noise-NCA checkpoint (a state dict or the seed notebook's whole-module file) or a model
folder. No code in a checkpoint ever runs (docs/model-format.md, "Importing checkpoints")."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..checkpoint_import import load_any_model
from ..images import load_target
from ..manifest import read_manifest, update_manifest
from ..model import LAPLACIAN_SPLITS
from ..model_format import export_model_folder, with_laplacian_split
from .common import Parser, check_output_dir, run_cli


def parser() -> argparse.ArgumentParser:
    p = Parser(prog="nca-export", description=__doc__)
    p.add_argument("model", help="checkpoint.pt of nca-train, a Noise-NCA .pt/.pth, or a model folder")
    p.add_argument("--out", required=True, help="output folder, e.g. public/models/bubbly_0101-rk4")
    p.add_argument("--noise-level", type=float, default=None, help="seed noise level; overrides a Noise-NCA file's own, required where it has none")
    p.add_argument("--texture", default=None, help="target image: its thumbnail is bundled, its name recorded")
    p.add_argument("--textures-dir", default="data/textures", help="where to find the texture named in the metadata")
    p.add_argument(
        "--laplacian-split",
        choices=LAPLACIAN_SPLITS,
        default=None,
        help="Laplacian split to record (matters only at dx != dy): noise-nca runs an official model as its own code "
        "does; default: the source's, separable for checkpoints (docs/model-format.md)",
    )
    p.add_argument("--solver", default=None, help="training solver of an imported checkpoint (default: --solver-pattern, else euler)")
    p.add_argument("--solver-pattern", default=None, help="read an import's training solver from its file name, e.g. '{solver}_{index}' for rk4_3.pt")
    p.add_argument("--name", default=None, help="display name (default: the output folder's name)")
    p.add_argument("--manifest", default=None, help="also add the model to this manifest.json")
    return p


def _main() -> None:
    args = parser().parse_args()
    check_output_dir(args.out, "--out")
    if args.manifest:
        read_manifest(Path(args.manifest))  # a bad manifest is found before the model is written
    model, meta = load_any_model(args.model, args.noise_level, solver=args.solver, solver_pattern=args.solver_pattern)
    if args.laplacian_split:
        model = with_laplacian_split(model, args.laplacian_split)
    image = Path(args.texture) if args.texture else (Path(args.textures_dir) / meta["texture"] if meta.get("texture") else None)
    target = load_target(image) if image else None
    if image:
        meta["texture"] = image.name
    out = Path(args.out)
    model_json = export_model_folder(model, out, meta, target, name=args.name or out.name)
    print(f"wrote {model_json}, {out / 'field.onnx'}" + (f", {out / 'target.png'}" if target is not None else ""))
    if args.manifest:
        update_manifest(Path(args.manifest), model_json)
        print(f"updated {args.manifest}")


def main() -> None:
    run_cli(_main)
