"""The membrane stays impermeable over a long run: the example tracks every solvent particle's side for 10^5 MD
steps."""
import os
import re
import subprocess
import sys

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "impermeability_check.py")


def test_no_solvent_crosses_the_membrane_in_1e5_steps():
    # 10^5 MD steps of dt = 0.005 ps (5000 collisions, 500 ps), bond flips on, thermostat on, counted every
    # 5000 steps: no particle may change sides (docs/model.md section 4), per particle, not by count.
    out = subprocess.run([sys.executable, EXAMPLE, "--steps", "100000", "--check", "5000"], check=True,
                         capture_output=True, text=True, timeout=3000).stdout
    print(out)
    counts = [int(m) for m in re.findall(r"steps: (\d+) inside", out)]
    moved = [int(m) for m in re.findall(r"(\d+) changed sides", out)]
    start = re.findall(r"inside \(start (\d+)\)", out)
    assert len(counts) == 20
    assert 1300 < int(start[0]) < 1550  # n times the enclosed volume (4/3 pi 3.3^3 nm^3, slightly less on the mesh)
    assert set(counts) == {int(start[0])}
    assert moved == [0] * 20
    assert "particles changed sides in 0 of 20 checks" in out
    bounces = int(re.findall(r"(\d+) bounces", out)[-1])
    flips = int(re.findall(r"(\d+) flips accepted", out)[-1])
    assert bounces > 10 ** 5 and flips > 1000
