"""CLI error style: one line on stderr, exit 2 for bad input, never a traceback."""

import subprocess
import sys

import pytest

from kinema.cli import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "kinema", *args], capture_output=True, text=True, timeout=300)


def test_version_and_help():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.startswith("kinema ")
    r = run("--help")
    assert r.returncode == 0 and "demo" in r.stdout


@pytest.mark.parametrize("args", [["nosuchcommand"], ["demo", "nosuchdemo"], ["demo", "--size", "big"], ["demo", "--fps", "-1"]])
def test_bad_input_is_one_line_exit_2(args):
    r = run(*args)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "Traceback" not in r.stderr and "error" in r.stderr


def test_demo_list_in_process(capsys):
    assert main(["demo", "--list"]) == 0


# -- bad input files, as a user hands them over (wave 8 fuzz): one line, exit 2, no traceback


def _bad_inputs(tmp_path):
    import struct

    (tmp_path / "adir").mkdir()
    files = {
        "missing": tmp_path / "missing.x",
        "directory": tmp_path / "adir",
        "empty": tmp_path / "empty.x",
        "wrong extension": tmp_path / "notes.ms3d",  # text named like a model
        "truncated": tmp_path / "cut.ms3d",
        "truncated lwv": tmp_path / "cut.lwv",
        "non-audio": tmp_path / "speech.wav",
    }
    files["empty"].write_bytes(b"")
    files["wrong extension"].write_text("hello, not a model\n")
    files["truncated"].write_bytes(b"MS3D000000" + struct.pack("<iH", 4, 5) + bytes(10))
    files["truncated lwv"].write_bytes(b"RIFF" + struct.pack("<I", 5000) + b"WAVEfmt " + struct.pack("<I", 16) + bytes(8))
    files["non-audio"].write_text("not audio at all\n")
    return files


COMMANDS = {
    "info": lambda f, out: ["info", str(f)],
    "convert": lambda f, out: ["convert", str(f), str(out / "o.glb")],
    "render": lambda f, out: ["render", str(f), "-o", str(out / "o.png")],
    "lwv2x": lambda f, out: ["lwv2x", str(f), str(out / "o.x")],
    "lipsync": lambda f, out: ["lipsync", str(f), "-o", str(out / "o.x")],
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("kind", ["missing", "directory", "empty", "wrong extension", "truncated", "truncated lwv", "non-audio"])
def test_bad_input_file_is_one_error_line(tmp_path, capsys, command, kind):
    f = _bad_inputs(tmp_path)[kind]
    out = tmp_path / "out"
    out.mkdir()
    assert main(COMMANDS[command](f, out)) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"kinema {command}: error: ") and "internal error" not in err and "Traceback" not in err, err
    assert f.name in err, err  # the line names the file
    assert list(out.iterdir()) == []  # and nothing was written
    if kind == "directory":
        assert "directory" in err, err


def test_bad_input_file_from_a_subprocess_has_no_traceback(tmp_path):
    f = _bad_inputs(tmp_path)["truncated"]
    r = run("info", str(f))
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "truncated MS3D file" in r.stderr and "@16" in r.stderr
