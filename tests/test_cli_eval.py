"""``sievemcl eval EST.tum REF.tum``: the statistics printed and in ``--json``, against values
worked out by hand, the plot, and bad input refused with one line."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from conftest import require_module
from sievemcl.cli import main
from sievemcl.io import write_tum


def _files(tmp_path: Path) -> tuple[Path, Path]:
    # The reference drives 1 m per second along x for 4 s. The estimate is 0.3 m to the left
    # at t = 1 and 0.4 m ahead at t = 3, elsewhere exact, and has a pose at t = 5 that nothing
    # in the reference is near.
    t = np.arange(5.0)
    ref = np.column_stack([t, np.zeros(5), np.zeros(5)])
    est = ref.copy()
    est[1, 1] = 0.3
    est[3, 0] += 0.4
    e, r = tmp_path / "est.tum", tmp_path / "ref.tum"
    write_tum(e, np.append(t, 5.0), np.vstack([est, [9.0, 9.0, 0.0]]))
    write_tum(r, t, ref)
    return e, r


def test_eval_json_by_hand(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    e, r = _files(tmp_path)
    out = tmp_path / "eval.json"
    assert main(["eval", str(e), str(r), "--json", str(out), "--delta", "2"]) == 0
    got = json.loads(out.read_text())
    assert set(got) == {"ape_trans", "ape_rot", "rpe_trans", "rpe_rot", "pairs"}
    # 5 of the 6 estimated poses have a reference pose within 0.01 s.
    assert got["pairs"] == 5
    # APE translation [0, 0.3, 0, 0.4, 0]: mean 0.7 / 5 = 0.14; rmse sqrt(0.25 / 5);
    # median 0; std: deviations -0.14, 0.16, -0.14, 0.26, -0.14, squares 0.0196 + 0.0256 +
    # 0.0196 + 0.0676 + 0.0196 = 0.152, / 5 = 0.0304.
    ape = got["ape_trans"]
    assert ape["mean"] == pytest.approx(0.14)
    assert ape["rmse"] == pytest.approx(math.sqrt(0.05))
    assert ape["median"] == pytest.approx(0.0, abs=1e-9)
    assert ape["std"] == pytest.approx(math.sqrt(0.0304))
    assert (ape["min"], ape["max"]) == pytest.approx((0.0, 0.4), abs=1e-9)
    assert got["ape_rot"]["max"] == pytest.approx(0.0, abs=1e-9)
    # RPE over 2 m along the estimate: its path is 0 -> (1, 0.3) -> (2, 0) -> (3.4, 0) -> (4,
    # 0), lengths sqrt(1.09) = 1.044, 2.088, 3.488, 4.088. From 0 the first >= 2 is index 2;
    # from 2.088 the first >= 4.088 is index 4. Pairs (0, 2), (2, 4): the estimate moves 2 m
    # like the reference in both: RPE 0.
    rpe = got["rpe_trans"]
    assert rpe["max"] == pytest.approx(0.0, abs=1e-9)
    printed = capsys.readouterr().out
    assert "5 pose pairs" in printed and "2 consecutive pairs" in printed
    assert "APE translation [m]" in printed and "0.2236" in printed  # rmse sqrt(0.05)

    # delta 1 m along the reference: pairs (0, 1), (1, 2), (2, 3), (3, 4). Each moves 1 m;
    # the estimate moves (1, 0.3), (1, -0.3), (1.4, 0), (0.6, 0): errors 0.3, 0.3, 0.4, 0.4.
    assert main(["eval", str(e), str(r), "--json", str(out), "--pairs-from-reference"]) == 0
    rpe = json.loads(out.read_text())["rpe_trans"]
    assert rpe["mean"] == pytest.approx(0.35) and rpe["rmse"] == pytest.approx(math.sqrt(0.125))


def test_eval_plot(tmp_path: Path) -> None:
    require_module("matplotlib", "plot")
    from PIL import Image

    e, r = _files(tmp_path)
    png = tmp_path / "eval.png"
    assert main(["eval", str(e), str(r), "--plot", str(png), "--quiet"]) == 0
    with Image.open(png) as im:
        assert im.format == "PNG" and im.width > 800 and im.height > 300


def test_eval_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    e, r = _files(tmp_path)
    assert main(["eval", str(e), str(r), "--max-diff", "-1"]) == 2
    assert "--max-diff" in capsys.readouterr().err
    # Nothing within 0.01 s: one line naming both files and both time spans.
    far = tmp_path / "far.tum"
    write_tum(far, np.array([100.0, 101.0]), np.zeros((2, 3)))
    assert main(["eval", str(far), str(r)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("sievemcl: error: ") and str(far) in err and "0.000..4.000 s" in err
    assert len(err.splitlines()) == 1
    bad = tmp_path / "bad.tum"
    bad.write_text("0 1 2\n")
    assert main(["eval", str(bad), str(r)]) == 2
    assert f"{bad}: line 1" in capsys.readouterr().err


def test_numbers_in_messages_are_plain_and_short(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``eval`` printed ``np.float64(...)``, and a time of 1e300 s 300 digits (issue 28, 12)."""
    ok = tmp_path / "ok.tum"
    ok.write_text("0.0 0 0 0 0 0 0 1\n1.0 1 0 0 0 0 0 1\n")
    back = tmp_path / "back.tum"
    back.write_text("0.0 0 0 0 0 0 0 1\n1.0 1 0 0 0 0 0 1\n0.5 1 0 0 0 0 0 1\n")
    huge = tmp_path / "huge.tum"
    huge.write_text("1e300 0 0 0 0 0 0 1\n2e300 1 0 0 0 0 0 1\n")
    for est, ref in ((back, ok), (huge, ok), (ok, huge)):
        assert main(["eval", str(est), str(ref)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "np." not in err[0] and len(err[0]) < 400, err
    assert main(["eval", str(huge), str(ok)]) == 2
    assert "1e+300" in capsys.readouterr().err


def test_huge_errors_print_short_and_json_stays_valid(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A neighbour of issue 28, 12 (a time of 1e300 s printed 300 digits): errors of 1e200 m
    printed 201-digit cells and an RMSE of inf (the squares overflowed), and errors past the
    largest float made ``--json`` end in a traceback (JSON has no infinity)."""
    import json

    ok = tmp_path / "ok.tum"
    ok.write_text("0.0 0 0 0 0 0 0 1\n1.0 1 0 0 0 0 0 1\n2.0 2 0 0 0 0 0 1\n")
    far = tmp_path / "far.tum"
    far.write_text("".join(f"{t}.0 1e200 0 0 0 0 0 1\n" for t in range(3)))
    assert main(["eval", str(far), str(ok)]) == 0
    out = capsys.readouterr().out
    table = [line for line in out.splitlines() if line.startswith(("APE", "RPE"))]
    assert len(table) == 4 and max(map(len, table)) < 90, out
    ape = next(line for line in out.splitlines() if line.startswith("APE translation"))
    assert ape.split()[3:] == ["1e+200", "1e+200", "1e+200", "0.0000", "1e+200", "1e+200"]
    js = tmp_path / "e.json"
    assert main(["eval", str(far), str(ok), "--json", str(js), "--quiet"]) == 0
    assert json.loads(js.read_text())["ape_trans"]["rmse"] == pytest.approx(1e200)
    a, b = tmp_path / "a.tum", tmp_path / "b.tum"
    a.write_text("0.0 1e308 0 0 0 0 0 1\n1.0 1e308 0 0 0 0 0 1\n")
    b.write_text("0.0 -1e308 0 0 0 0 0 1\n1.0 -1e308 0 0 0 0 0 1\n")
    assert main(["eval", str(a), str(b), "--json", str(js), "--quiet"]) == 0
    assert json.loads(js.read_text())["ape_trans"]["rmse"] is None  # inf: JSON's null
    assert "Traceback" not in capsys.readouterr().err
