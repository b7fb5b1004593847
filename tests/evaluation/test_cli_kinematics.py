"""The CLI skeleton: --version, --help, kinematics, and bad input -> one line, exit 2."""

import json
import subprocess
import sys

import pytest

from evaluation.cli import main


def test_version_and_help(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.startswith("robotenis ")
    with pytest.raises(SystemExit):
        main(["kinematics", "--help"])
    assert "--robot" in capsys.readouterr().out


def test_home_pose_json(capsys):
    assert main(["kinematics", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["P_m"][2] == pytest.approx(0.75127, abs=5e-6)


def test_ik_text(capsys):
    assert main(["kinematics", "--robot", "table1", "--point", "0", "0", "800"]) == 0
    assert "P  [mm]" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "file_text", "message"),
    [
        (["--robot", "{file}"], None, "cannot read parameter file"),
        (["--robot", "{file}"], "{oops", "is not valid JSON"),
        (["--robot", "{file}"], '{"a": [1, 1, 1]}', "parameter keys must be exactly"),
        (["--point", "0", "0", "3000"], None, "outside the workspace"),
    ],
)
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, args, file_text, message):
    path = tmp_path / "robot.json"
    if file_text is not None:
        path.write_text(file_text)
    code = main(["kinematics", *[a.replace("{file}", str(path)) for a in args]])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and len(err.strip().splitlines()) == 1


def test_nan_argument_refused_by_the_console_script():
    proc = subprocess.run([sys.executable, "-m", "evaluation.cli", "kinematics", "--q", "0", "nan", "0"],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    assert "must be finite" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
