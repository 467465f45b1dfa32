"""The TypeScript runtime's generated constants (nca_lab/codegen.py) are current: each file is
exactly what the Python definitions give now, and the command says which are not."""

import subprocess
import sys

import re

from nca_lab.codegen import GENERATED, field_filters_wgsl, solver_coefficients_ts, stale
from nca_lab.model import raw_stencils
from nca_lab.tableaux import EMBEDDED_PAIRS, TABLEAUX

from conftest import REPO


def test_every_generated_file_is_current():
    assert stale(REPO) == [], "run python -m nca_lab codegen"
    assert set(GENERATED) == {
        "src/solvers/coefficients.generated.ts", "src/model/constants.generated.ts", "shaders/filters.generated.wgsl", "docs/schemas/model.schema.json", "docs/schemas/manifest.schema.json",
    }  # fmt: skip


def test_the_field_kernel_gets_the_models_sobel_weights():
    consts = {name: float(v) for name, v in re.findall(r"^const (\w+): f32 = ([-0-9.e]+);$", field_filters_wgsl(), re.M)}
    e, m = consts["SOBEL_EDGE"], consts["SOBEL_MID"]
    assert raw_stencils()[1].tolist() == [[-e, 0, e], [-m, 0, m], [-e, 0, e]]
    assert "shaders/field.wgsl.tmpl" in field_filters_wgsl() and (REPO / "shaders/field.wgsl.tmpl").read_text().count("//@include filters.generated.wgsl") == 1


def test_the_coefficients_are_written_as_the_doubles_python_computes():
    text = solver_coefficients_ts()
    assert "0.16666666666666666" in text and repr(float(EMBEDDED_PAIRS["dopri5"].e[3])) in text  # 71/1920, from the rationals
    assert text.index("euler:") < text.index("rk4:") and list(TABLEAUX)[-1] == "rk4"


def test_check_names_a_stale_file_and_codegen_mends_it(tmp_path):
    (tmp_path / "src" / "solvers").mkdir(parents=True)
    (tmp_path / "src" / "model").mkdir()
    (tmp_path / "src" / "solvers" / "coefficients.generated.ts").write_text("// edited by hand\n")
    check = [sys.executable, "-m", "nca_lab", "codegen", "--repo", str(tmp_path), "--check"]
    res = subprocess.run(check, capture_output=True, text=True)
    assert res.returncode == 1 and "out of date: src/solvers/coefficients.generated.ts" in res.stderr and "constants.generated.ts" in res.stderr
    subprocess.run([sys.executable, "-m", "nca_lab", "codegen", "--repo", str(tmp_path)], check=True, capture_output=True)
    assert subprocess.run(check, capture_output=True).returncode == 0
    bad = subprocess.run([sys.executable, "-m", "nca_lab", "codegen", "--repo", str(tmp_path / "nowhere")], capture_output=True, text=True)
    assert bad.returncode == 2 and "holds no src/ folder" in bad.stderr
