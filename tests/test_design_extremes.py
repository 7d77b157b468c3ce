"""The design tools at extreme and degenerate values of every flag: each refusal is one line, exit 2, that
starts with the flag the user gave and says its allowed range; nothing is written.  The ends of the
ranges themselves are accepted and give finite results."""

import json
import math

import pytest

from wmr_cosim.cli import main

TUNE = {"--beta": "4", "--t-sigma": "1", "--k-p": "1", "--h": "0.1", "--b-e": "0.3"}
SENSITIVITY = {"--param": "k_p", "--input": "reference", "--points": "11"}
DESIGN = {"--points": "3"}
BASE = {"tune": TUNE, "sensitivity": SENSITIVITY, "design": DESIGN}


def argv(command, out, changes):
    options = {**BASE[command], **changes}
    if command != "tune":
        options["--out"] = str(out)
    return [command, *[text for pair in options.items() for text in pair]]


def run(capsys, args):
    try:
        status = main(args)
    except SystemExit as e:  # argparse
        status = e.code
    out, err = capsys.readouterr()
    return status, out, err


TIME = "from 1e-09 to 1e+09 s"
GAIN = "from 1e-12 to 1e+12"
BETA = "1 < beta < 20"
MNP = "1e-06 <= m < n < p < 2"

# (command, changed flags, the flag named first, fragments of the allowed range)
REFUSED = [
    # tune: beta
    ("tune", {"--beta": "0"}, "--beta", [BETA]),
    ("tune", {"--beta": "-1"}, "--beta", [BETA]),
    ("tune", {"--beta": "1"}, "--beta", [BETA, "needs beta > 1"]),
    ("tune", {"--beta": "20"}, "--beta", [BETA, "stop at beta = 20"]),
    ("tune", {"--beta": "20.000000000000004"}, "--beta", ["beta = 20.000000000000004", BETA]),
    ("tune", {"--beta": "1e300"}, "--beta", ["beta = 1e+300", BETA]),
    ("tune", {"--beta": "1e-300"}, "--beta", ["beta = 1e-300", BETA]),
    ("tune", {"--beta": "nan"}, "--beta", ["'nan' is not a finite number", BETA]),
    ("tune", {"--beta": "inf"}, "--beta", ["'inf' is not a finite number", BETA]),
    ("tune", {"--beta": "-inf"}, "--beta", ["'-inf' is not a finite number", BETA]),
    ("tune", {"--beta": "-1e300"}, "--beta", ["beta = -1e+300", BETA]),
    # tune: T_sigma, k_p, B_e (the huge B_e used to be refused as "B_du = inf")
    ("tune", {"--t-sigma": "0"}, "--t-sigma", ["T_sigma = 0", TIME]),
    ("tune", {"--t-sigma": "-1"}, "--t-sigma", ["T_sigma = -1", TIME]),
    ("tune", {"--t-sigma": "1e300"}, "--t-sigma", ["T_sigma = 1e+300", TIME]),
    ("tune", {"--t-sigma": "1e-300"}, "--t-sigma", ["T_sigma = 1e-300", TIME]),
    ("tune", {"--t-sigma": "5e-324"}, "--t-sigma", ["T_sigma = 5e-324", TIME]),
    ("tune", {"--t-sigma": "nan"}, "--t-sigma", ["'nan'", TIME]),
    ("tune", {"--k-p": "0"}, "--k-p", ["k_p = 0", GAIN]),
    ("tune", {"--k-p": "1e308"}, "--k-p", ["k_p = 1e+308", GAIN]),
    ("tune", {"--k-p": "5e-324"}, "--k-p", ["k_p = 5e-324", GAIN]),
    ("tune", {"--k-p": "-inf"}, "--k-p", ["'-inf'", GAIN]),
    ("tune", {"--b-e": "1e308", "--k-p": "1e-10"}, "--b-e", ["B_e = 1e+308", GAIN]),
    ("tune", {"--b-e": "1e300"}, "--b-e", ["B_e = 1e+300", GAIN]),
    ("tune", {"--b-e": "5e-324"}, "--b-e", ["B_e = 5e-324", GAIN]),
    ("tune", {"--b-e": "-0.3"}, "--b-e", ["B_e = -0.3", GAIN]),
    ("tune", {"--b-e": "inf"}, "--b-e", ["'inf'", GAIN]),
    # tune: h, against 2 T_c
    ("tune", {"--h": "0"}, "--h", ["h = 0", "from 1e-09 s to below 2 T_c"]),
    ("tune", {"--h": "1e-300"}, "--h", ["h = 1e-300", "from 1e-09 s to below 2 T_c = 2 beta T_sigma = 8 s"]),
    ("tune", {"--h": "5e-324", "--b-e": "5e-324"}, "--h", ["h = 5e-324"]),  # was "B_de = 0"
    ("tune", {"--h": "8"}, "--h", ["h = 8 s", "< 2 T_c = 8 s"]),
    ("tune", {"--h": "8.000000000000002"}, "--h", ["h = 8.000000000000002 s", "< 2 T_c = 8 s"]),
    ("tune", {"--h": "1e300"}, "--h", ["h = 1e+300 s", "< 2 T_c = 8 s"]),
    ("tune", {"--h": "2.1", "--beta": "1.05"}, "--h", ["< 2 T_c = 2.1 s"]),
    ("tune", {"--h": "-nan"}, "--h", ["'-nan'", "2 T_c"]),
    # tune: singleton positions, the one given is named
    ("tune", {"--m": "0"}, "--m", [MNP]),
    ("tune", {"--m": "1e-300"}, "--m", ["m, n, p = 1e-300, 1.2, 1.4", MNP]),
    ("tune", {"--m": "1.3"}, "--m", ["m, n, p = 1.3, 1.2, 1.4", MNP]),
    ("tune", {"--n": "1.4"}, "--n", [MNP]),
    ("tune", {"--p": "2"}, "--p", [MNP]),
    ("tune", {"--p": "1e300"}, "--p", [MNP]),
    ("tune", {"--m": "1e300"}, "--m", [MNP]),
    ("tune", {"--n": "inf"}, "--n", ["'inf'", MNP]),
    # sensitivity
    ("sensitivity", {"--beta": "1"}, "--beta", [BETA]),
    ("sensitivity", {"--beta": "1e300"}, "--beta", [BETA]),
    ("sensitivity", {"--t-sigma": "1e-300"}, "--t-sigma", [TIME]),
    ("sensitivity", {"--t-sigma": "1e308"}, "--t-sigma", [TIME]),  # was "stop_time = inf"
    ("sensitivity", {"--t-sigma": "0"}, "--t-sigma", [TIME]),
    ("sensitivity", {"--k-p": "1e-300"}, "--k-p", [GAIN]),  # ran with overflow warnings
    ("sensitivity", {"--k-p": "1e300"}, "--k-p", [GAIN]),
    ("sensitivity", {"--stop-time": "0"}, "--stop-time", ["from 4e-06 to 4e+06 s", "times T_c"]),
    ("sensitivity", {"--stop-time": "1e300"}, "--stop-time", ["from 4e-06 to 4e+06 s"]),
    ("sensitivity", {"--stop-time": "1e-300"}, "--stop-time", ["from 4e-06 to 4e+06 s"]),
    ("sensitivity", {"--stop-time": "-1e300"}, "--stop-time", ["stop_time = -1e+300"]),
    ("sensitivity", {"--stop-time": "inf"}, "--stop-time", ["'inf'", "times T_c = beta T_sigma"]),
    ("sensitivity", {"--stop-time": "1", "--t-sigma": "1e6"}, "--stop-time", ["from 4 to 4e+12 s"]),
    ("sensitivity", {"--delta": "-1"}, "--delta", ["delta = -1", "from -0.999999999999 to 999999999999.0",
                                                    "k_p0 (1 + delta) stays from 1e-12 to 1e+12"]),
    ("sensitivity", {"--delta": "1e300"}, "--delta", ["from -0.999999999999 to 999999999999.0"]),
    ("sensitivity", {"--delta": "-inf"}, "--delta", ["'-inf'", "> -1"]),
    ("sensitivity", {"--delta": "2e9", "--param": "T_sigma"}, "--delta", ["T_sigma0 (1 + delta) stays from 1e-09 to 1e+09 s"]),
    ("sensitivity", {"--delta": "1e6", "--param": "T_sigma", "--stop-time": "4e6"}, "--delta, --stop-time",
     ["unstable", "overflows before the stop time"]),
    ("sensitivity", {"--points": "1"}, "--points", ["points = 1", "2..1000000"]),
    ("sensitivity", {"--points": "1000001"}, "--points", ["2..1000000"]),
    ("sensitivity", {"--points": "1e6"}, "--points", ["'1e6' is not a decimal integer", "2..1000000"]),
    ("sensitivity", {"--points": "4294967297"}, "--points", ["points = 4294967297", "2..1000000"]),
    # design
    ("design", {"--beta-min": "1"}, "--beta-min", ["1 < beta_min < 20"]),
    ("design", {"--beta-min": "1.0000000000000002"}, "--beta-min", ["must be >= 1.0064", "200000 samples"]),
    ("design", {"--beta-min": "1.0064", "--band": "1e-6"}, "--beta-min", ["must be >= 1.0104"]),
    ("design", {"--beta-min": "2.6180339887498953", "--filter": "16"}, "--beta-min", ["must be >= 2.6301"]),
    ("design", {"--beta-min": "2.618033988749895", "--filter": "16"}, "--beta-min", ["exists only for beta > 2.6180"]),
    ("design", {"--beta-min": "1e300"}, "--beta-min", ["1 < beta_min < 20"]),
    ("design", {"--beta-min": "-1e-300"}, "--beta-min", ["1 < beta_min < 20"]),
    ("design", {"--beta-max": "20.000000000000004"}, "--beta-max", ["1 < beta_max <= 20"]),
    ("design", {"--beta-max": "1.0000000000000002"}, "--beta-max", ["must be > 1.05, the default first beta"]),
    ("design", {"--beta-max": "2.618", "--filter": "16"}, "--beta-max", ["must be > 2.65, the default first beta"]),
    ("design", {"--beta-min": "3", "--beta-max": "3"}, "--beta-min, --beta-max", ["must be < beta_max = 3"]),
    ("design", {"--beta-max": "nan"}, "--beta-max", ["'nan'", "1 < beta_max <= 20"]),
    ("design", {"--band": "0"}, "--band", ["1e-06 <= band < 1"]),
    ("design", {"--band": "1"}, "--band", ["1e-06 <= band < 1"]),
    ("design", {"--band": "1.0000000000000002"}, "--band", ["band = 1.0000000000000002", "1e-06 <= band < 1"]),
    ("design", {"--band": "1e-300"}, "--band", ["1e-06 <= band < 1"]),
    ("design", {"--band": "-inf"}, "--band", ["'-inf'", "1e-06 <= band < 1"]),
    ("design", {"--points": "1"}, "--points", ["2..10000"]),
    ("design", {"--points": "4294967297"}, "--points", ["2..10000"]),
    ("design", {"--points": "2.5"}, "--points", ["'2.5' is not a decimal integer", "2..10000"]),
]


def _case_id(case):
    command, changes, _, _ = case
    return f"{command} " + " ".join(f"{k} {v}" for k, v in changes.items())


@pytest.mark.parametrize("command, changes, flag, fragments", REFUSED, ids=[_case_id(c) for c in REFUSED])
def test_refusals_name_the_flag_given_and_its_range(capsys, tmp_path, command, changes, flag, fragments):
    out = tmp_path / "out"
    status, stdout, err = run(capsys, argv(command, out, changes))
    lines = err.strip().splitlines()
    assert status == 2 and stdout == "" and len(lines) == 1 and "Traceback" not in err, err
    line = lines[0]
    assert line.startswith(f"wmr-cosim {command}: error: ")
    assert f"{flag}: " in line or f"argument {flag}: " in line, line
    for fragment in fragments:
        assert fragment in line, line
    assert not out.exists()  # refused before anything is written


@pytest.mark.parametrize("changes", [
    {"--beta": "1.0000000000000002"}, {"--beta": "19.999999999999996"},
    {"--t-sigma": "1e-9", "--h": "1e-9", "--k-p": "1e12", "--b-e": "1e-12"},
    {"--t-sigma": "1e9", "--h": "1e-9", "--k-p": "1e12", "--b-e": "1e-12", "--beta": "19.99"},
    {"--t-sigma": "1e-9", "--h": "7.9999999999e-9", "--k-p": "1e-12", "--b-e": "1e12"},
    {"--m": "1e-6", "--n": "1.9999999999999996", "--p": "1.9999999999999998"},
])
def test_tune_at_the_ends_of_the_ranges_gives_finite_non_zero_values(capsys, changes):
    status, out, err = run(capsys, argv("tune", None, changes) + ["--json"])
    assert status == 0, err
    data = json.loads(out)
    values = [v for k, v in data.items() if k != "singletons"] + list(data["singletons"].values())
    assert all(math.isfinite(v) for v in values)
    assert sum(v == 0.0 for v in values) == 1  # only the ZE singleton


@pytest.mark.parametrize("changes", [
    {"--t-sigma": "1e-9", "--k-p": "1e-12", "--param": "T_sigma", "--delta": "0.5"},
    {"--t-sigma": "1e9", "--k-p": "1e12", "--input": "disturbance", "--stop-time": "4e15"},
    {"--beta": "1.0000000000000002", "--delta": "-0.999999999999"},
])
def test_sensitivity_at_the_ends_of_the_ranges_writes_finite_columns(capsys, tmp_path, changes):
    status, _, err = run(capsys, argv("sensitivity", tmp_path, changes))
    assert status == 0 and err == "", err
    rows = (tmp_path / "sensitivity.csv").read_text().splitlines()[1:]
    assert rows and all(math.isfinite(float(v)) for row in rows for v in row.split(","))
