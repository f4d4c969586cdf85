"""The learner benchmark's output folder (crates/py/bench/learners.py):
it writes only into a folder of its own and never deletes a user's file.
These tests call its output functions directly (no river needed)."""

import importlib.util
import os
import pathlib

import pytest

BENCH = pathlib.Path(__file__).resolve().parents[1] / "bench" / "learners.py"


@pytest.fixture(scope="module")
def learners():
    spec = importlib.util.spec_from_file_location("learners_bench", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


FILES = {"learners.json": "{}\n", "learners.md": "| a |\n"}


def listing(d):
    return sorted(p.name for p in d.iterdir())


def test_a_new_folder_gets_the_files_and_their_manifest(learners, tmp_path):
    out = tmp_path / "a" / "b"
    learners.commit(out, FILES)
    assert listing(out) == [".learners-files", "learners.json", "learners.md"]
    assert (out / "learners.md").read_text() == "| a |\n"
    # The mode a plain mkdir gives (not mkdtemp's private 0700).
    mask = os.umask(0)
    os.umask(mask)
    assert out.stat().st_mode & 0o777 == 0o777 & ~mask
    # Nothing else is left beside it (no staging folder).
    assert listing(tmp_path / "a") == ["b"]


def test_a_rerun_replaces_its_own_files(learners, tmp_path):
    out = tmp_path / "o"
    learners.commit(out, FILES)
    learners.commit(out, {"learners.json": "[1]\n", "learners.md": "new\n"})
    assert (out / "learners.json").read_text() == "[1]\n"
    assert listing(out) == [".learners-files", "learners.json", "learners.md"]
    assert listing(tmp_path) == ["o"]


def test_a_folder_holding_a_users_file_is_refused_and_left_as_it_was(learners, tmp_path):
    out = tmp_path / "home"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(learners.OutError, match="notes.txt"):
        learners.commit(out, FILES)
    assert listing(out) == ["notes.txt"]
    assert (out / "notes.txt").read_text() == "mine"
    assert listing(tmp_path) == ["home"]


def test_a_result_edited_since_is_no_longer_the_scripts(learners, tmp_path):
    out = tmp_path / "o"
    learners.commit(out, FILES)
    (out / "learners.md").write_text("my edits")
    with pytest.raises(learners.OutError, match="learners.md"):
        learners.commit(out, FILES)
    assert (out / "learners.md").read_text() == "my edits"


def test_a_forged_manifest_claims_nothing_without_the_hash(learners, tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "thesis.tex").write_text("x")
    (out / ".learners-files").write_text("thesis.tex\n" + "0" * 64 + "  thesis.tex\n")
    with pytest.raises(learners.OutError, match="thesis.tex"):
        learners.check_out(out)
    assert (out / "thesis.tex").read_text() == "x"


def test_an_out_that_is_a_file_is_refused(learners, tmp_path):
    f = tmp_path / "results"
    f.write_text("keep")
    with pytest.raises(learners.OutError, match="is a file"):
        learners.commit(f, FILES)
    with pytest.raises(learners.OutError, match="is a file"):
        learners.check_out(f / "sub")
    assert f.read_text() == "keep"


def test_the_command_line_refuses_before_any_work_with_status_2(learners, tmp_path, capsys):
    out = tmp_path / "home"
    out.mkdir()
    (out / "data.csv").write_text("1,2\n")
    with pytest.raises(SystemExit) as e:
        learners.main(["--out", str(out)])
    assert e.value.code == 2
    assert "data.csv" in capsys.readouterr().err
    assert listing(out) == ["data.csv"]


def test_a_symlinked_out_stays_a_symlink(learners, tmp_path):
    real = tmp_path / "real"
    learners.commit(real, FILES)
    link = tmp_path / "link"
    link.symlink_to(real)
    args = learners.parse_args(["--out", str(link)])
    learners.commit(args.out, {"learners.json": "[2]\n", "learners.md": "m\n"})
    assert link.is_symlink()
    assert (link / "learners.json").read_text() == "[2]\n"


def test_a_missing_binary_is_named_with_status_2_and_nothing_is_written(learners, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("HEXAFLY_BIN", str(tmp_path / "no-such-hexafly"))
    out = tmp_path / "o"
    with pytest.raises(SystemExit) as e:
        learners.main(["--out", str(out)])
    assert e.value.code == 2
    assert "no-such-hexafly" in capsys.readouterr().err
    assert listing(tmp_path) == []
