"""hexafly.save_figure and the examples that use it: a figure replaces only
a figure hexafly wrote there, unchanged; a user's file is refused and left
as it was."""

import os
import runpy
import sys

import pytest

import hexafly

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from PIL import Image  # noqa: E402


def figure(y):
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1, 2], y)
    return fig


def test_a_figure_replaces_its_own_earlier_figure(tmp_path):
    p = tmp_path / "f.png"
    hexafly.save_figure(figure([0, 1, 0]), p)
    first = p.read_bytes()
    hexafly.save_figure(figure([1, 0, 1]), p)
    assert p.read_bytes() != first
    with Image.open(p) as img:
        assert img.format == "PNG" and "hexafly-pixels" in img.text
    # Nothing is left beside it.
    assert sorted(os.listdir(tmp_path)) == ["f.png"]


@pytest.mark.parametrize("content", [b"my thesis", b"\x89PNG\r\n\x1a\n not really"])
def test_a_users_file_is_refused_and_left_as_it_was(tmp_path, content):
    p = tmp_path / "thesis.png"
    p.write_bytes(content)
    with pytest.raises(FileExistsError, match="thesis.png"):
        hexafly.save_figure(figure([0, 1, 0]), p)
    assert p.read_bytes() == content
    assert sorted(os.listdir(tmp_path)) == ["thesis.png"]


def test_a_png_of_the_users_own_is_refused(tmp_path):
    p = tmp_path / "plot.png"
    figure([0, 1, 0]).savefig(p)  # plain matplotlib, no tag
    before = p.read_bytes()
    with pytest.raises(FileExistsError):
        hexafly.save_figure(figure([1, 1, 1]), p)
    assert p.read_bytes() == before


def test_a_figure_edited_since_is_no_longer_hexaflys(tmp_path):
    p = tmp_path / "f.png"
    hexafly.save_figure(figure([0, 1, 0]), p)
    with Image.open(p) as img:
        img.load()
        text = dict(img.text)
        edited = img.copy()
    edited.putpixel((3, 3), (255, 0, 0, 255))
    from PIL import PngImagePlugin

    info = PngImagePlugin.PngInfo()
    for k, v in text.items():  # the tag copied along, as an editor might
        info.add_text(k, v)
    edited.save(p, pnginfo=info)
    before = p.read_bytes()
    with pytest.raises(FileExistsError):
        hexafly.check_figure_path(p)
    assert p.read_bytes() == before


def test_a_folder_or_a_missing_parent_is_refused(tmp_path):
    with pytest.raises(FileExistsError):
        hexafly.check_figure_path(tmp_path)
    with pytest.raises(ValueError, match="does not exist"):
        hexafly.check_figure_path(tmp_path / "no" / "f.png")


def test_the_example_refuses_a_users_file_before_any_work_with_status_2(tmp_path, root, capsys):
    p = tmp_path / "mine.png"
    p.write_bytes(b"keep")
    argv = sys.argv
    sys.argv = ["stream_and_flight.py", str(p)]
    try:
        with pytest.raises(SystemExit) as e:
            runpy.run_path(str(root / "crates" / "py" / "examples" / "stream_and_flight.py"), run_name="__main__")
    finally:
        sys.argv = argv
    assert e.value.code == 2
    err = capsys.readouterr()
    assert "mine.png" in err.err and "GENEFIS" not in err.out
    assert p.read_bytes() == b"keep"
