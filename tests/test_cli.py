"""The ``bicast`` command: the demo manoeuvre reports what happened; bad input gets one clear line."""

from bicast_sim.cli import main


def test_demo_reaches_target_a(capsys):
    assert main(["demo", "--target", "A"]) == 0
    out = capsys.readouterr().out
    assert "reached" in out and "wall contacts 0" in out and "stayed on the lid" in out


def test_demo_rejects_unknown_target_and_bad_file(capsys, tmp_path):
    assert main(["demo", "--target", "Z"]) == 2
    assert "unknown target 'Z'" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "b"\nstart = "a"\n[nodes]\na = [0, 0]\n[targets]\nA = "q"\n[[vessels]]\nfrom = "a"\nto = "q"\nwidth_mm = 3\n')
    assert main(["demo", "--phantom", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and err.count("\n") == 1
