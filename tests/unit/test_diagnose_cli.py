"""`gripcomfort diagnose` end to end on demo inputs; JSON shape; bad input → exit 2."""

import json

from click.testing import CliRunner

from gripcomfort.cli import main

SHAPE_FINDING = {"target", "covariate", "form", "estimate", "p_value", "q_value",
                 "variance_explained"}
SHAPE_GAIN = {"target", "metric", "validation", "before", "after", "relative_reduction", "ci"}


def test_demo_writes_report_plots_and_json_in_the_issue_shape(tmp_path):
    out, js = tmp_path / "out", tmp_path / "d.json"
    r = CliRunner().invoke(main, ["diagnose", "--demo", "level", "--seed", "4", "--out", str(out),
                                  "--json", str(js)])
    assert r.exit_code == 0, r.output
    obj = json.loads(js.read_text())
    assert set(obj) == {"targets", "findings", "cause", "extension", "gain"}
    assert all(set(v) == {"n", "bias", "rmse"} for v in obj["targets"].values())
    assert obj["findings"] and all(set(f) == SHAPE_FINDING for f in obj["findings"])
    ve = [f["variance_explained"] for f in obj["findings"]]
    assert ve[0] == max(ve)
    assert set(obj["gain"]) == SHAPE_GAIN and obj["gain"]["metric"] == "rmse"
    assert obj["cause"]["statistical"]["statement"]
    text = (out / "diagnosis.md").read_text()
    assert "## Findings" in text and "## Gain" in text
    pngs = list((out / "plots").glob("*.png"))
    assert pngs and pngs[0].read_bytes()[:4] == b"\x89PNG"
    assert (out / "errors.csv").is_file() and (out / "findings.csv").is_file()


def test_user_files_and_null_result(tmp_path):
    r = CliRunner().invoke(main, ["diagnose", "--demo", "null", "--out", str(tmp_path / "a")])
    assert r.exit_code == 0
    js = tmp_path / "n.json"
    r = CliRunner().invoke(main, ["diagnose", str(tmp_path / "a" / "measured.csv"), "--simulated",
                                  str(tmp_path / "a" / "simulated.csv"), "--out",
                                  str(tmp_path / "b"), "--json", str(js)])
    assert r.exit_code == 0, r.output
    obj = json.loads(js.read_text())
    assert obj["findings"] == [] and obj["cause"] is None and obj["gain"] is None


def test_bad_input_exit_2_one_line(tmp_path):
    m = tmp_path / "m.csv"
    m.write_text("subject,diameter_mm,comfort\nS1,40,oops\n")
    s = tmp_path / "s.csv"
    s.write_text("subject,diameter_mm,comfort\nS1,40,0.1\n")
    r = CliRunner().invoke(main, ["diagnose", str(m), "--simulated", str(s), "--out",
                                  str(tmp_path / "o")])
    assert r.exit_code == 2 and "comfort" in r.output and "m.csv:2" in r.output
    m.write_text("diameter_mm,comfort\n40,0.1\n")
    r = CliRunner().invoke(main, ["diagnose", str(m), "--simulated", str(s), "--out",
                                  str(tmp_path / "o")])
    assert r.exit_code == 2 and "subject" in r.output


def test_matrix_and_simulated_exclude_each_other_and_resimulate_needs_a_matrix(tmp_path):
    m = tmp_path / "m.csv"
    m.write_text("subject,diameter_mm,comfort\nS1,40,0.1\n")
    for extra, says in ((["--matrix", "decks/matrix.toml", "--simulated", str(m)], "not both"),
                        (["--resimulate", "--simulated", str(m)], "give --matrix")):
        r = CliRunner().invoke(main, ["diagnose", str(m), *extra, "--out", str(tmp_path / "o")])
        assert r.exit_code == 2 and says in r.output, r.output
    r = CliRunner().invoke(main, ["diagnose", "--demo", "resimulate", "--candidates", "nope",
                                  "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "unknown" in r.output
