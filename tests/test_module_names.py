"""Two builds of one component in one process each run their own code.

Every FMU in a process shares Python's table of modules.  With names that did not depend
on the content (``wmr_plant`` and ``_wmr_plant``), the second plant FMU loaded ran the
first one's code: pythonfmu found ``wmr_plant`` already imported.  Here a second plant is
built from a copy of wmr_cosim that differs in one default (x0 = 7 m instead of the paper's
10 m), and both run side by side in this process, the paper's first and after.
"""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import wmr_cosim
from conftest import get, set_
from wmr_cosim.components.build import build_record, fmu_path
from wmr_cosim.core import paper_case

VARIANT_X0 = 7.0


@pytest.fixture(scope="module")
def variant(tmp_path_factory):
    """The plant FMU built, by another process, from a copy of wmr_cosim whose x0 default is 7 m."""
    root = tmp_path_factory.mktemp("variant")
    shutil.copytree(Path(wmr_cosim.__file__).parent, root / "wmr_cosim", ignore=shutil.ignore_patterns("__pycache__"))
    interface = root / "wmr_cosim" / "components" / "plant_fmu" / "component.py"
    text = interface.read_text()
    changed = text.replace('parameter("x0", paper_case.START[0],', f'parameter("x0", {VARIANT_X0!r},')
    assert changed != text, "the x0 default is no longer where this test changes it"
    interface.write_text(changed)
    out = root / "fmus"
    build = ("import sys, wmr_cosim.components.build as b; assert b.__file__.startswith(sys.argv[2]); "
             "b.build_fmu('plant', sys.argv[1])")
    subprocess.run([sys.executable, "-c", build, str(out), str(root)], check=True, cwd=root,
                   env={**os.environ, "PYTHONPATH": str(root)}, capture_output=True, text=True)
    return fmu_path(out, "plant")


def test_the_names_of_an_fmus_code_are_unique_to_its_content(fmu_dir, variant):
    ours, theirs = build_record(fmu_path(fmu_dir, "plant")), build_record(variant)
    assert ours["fingerprint"] != theirs["fingerprint"]
    for fmu, record in ((fmu_path(fmu_dir, "plant"), ours), (variant, theirs)):
        with zipfile.ZipFile(fmu) as z:
            names = z.namelist()
            entry = z.read("resources/slavemodule.txt").decode().strip()
        tag = record["fingerprint"][:12]
        assert entry == f"wmr_plant_{tag}"
        assert f"resources/{entry}.py" in names
        assert f"resources/_wmr_plant_{tag}/components/plant_fmu/wmr_plant.py" in names


def test_two_builds_of_the_plant_in_one_process_each_run_their_own(fmu_dir, variant, host):
    paper = host.instantiate(fmu_path(fmu_dir, "plant"), "paper")
    other = host.instantiate(variant, "variant")
    again = host.instantiate(fmu_path(fmu_dir, "plant"), "paper again")
    assert get(paper, "x") == get(again, "x") == [paper_case.START[0]]
    assert get(other, "x") == [VARIANT_X0]
    for k in range(20):  # the same inputs: the same motion, from the two starts
        for s in (paper, other, again):
            set_(s, u1=0.05, u2=0.01)
            s.doStep(k * 0.1, 0.1)
    (x_paper, y_paper), (x_other, y_other) = get(paper, "x", "y"), get(other, "x", "y")
    assert x_paper > paper_case.START[0]  # it moved
    assert x_other - VARIANT_X0 == pytest.approx(x_paper - paper_case.START[0], rel=1e-12)
    assert y_other == pytest.approx(y_paper, rel=1e-12)
    assert get(again, "x", "y") == [x_paper, y_paper]
    loaded = {name for name in sys.modules if name.startswith("wmr_plant_")}
    assert {f"wmr_plant_{build_record(f)['fingerprint'][:12]}" for f in (fmu_path(fmu_dir, "plant"), variant)} <= loaded
