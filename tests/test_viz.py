import numpy as np
import pytest
from browser import hue_present, screenshot
from click.testing import CliRunner

from transpressor import Transpressor
from transpressor.cli import main
from transpressor.poses import paper_pose
from transpressor.viz import show_solutions

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def viewer():
    import meshcat

    return meshcat.Visualizer()


def _shots(viewer, layout, tmp_path):
    """Screenshots of the scene and of the same scene (same camera) with the arms removed."""
    v = show_solutions(Transpressor(), paper_pose(), layout=layout, viewer=viewer)
    full = tmp_path / f"{layout}.html"
    full.write_text(v.static_html())
    viewer["ik"].delete()
    empty = tmp_path / f"{layout}_empty.html"
    empty.write_text(viewer.static_html())
    img = screenshot(full.as_uri(), tmp_path / f"{layout}.png")
    ref = screenshot(empty.as_uri(), tmp_path / f"{layout}_empty.png")
    return v, img, ref


def test_static_html_shows_all_16_solutions_in_their_colours(viewer, tmp_path):
    v, img, ref = _shots(viewer, "grid", tmp_path)
    assert len(v.visualizers) == 16 and all(n.startswith("ik/sol_") for n in v.nodes)
    text = (tmp_path / "grid.html").read_text()
    assert "<script" in text and "src=\"http" not in text  # self-contained: no external scripts
    changed = np.abs(img - ref).max(axis=2) > 0.05
    assert changed.mean() > 0.005, changed.mean()  # > 2400 pixels of 800 x 600
    present = [hue_present(img, changed, c) for c in v.colours]
    assert sum(present) == 16, present
    if __import__("os").environ.get("UPDATE_SCREENSHOT"):
        __import__("shutil").copy(tmp_path / "grid.png", ROOT / "docs" / "solutions_16.png")


def test_live_server_shows_the_same_scene_as_the_static_html(viewer, tmp_path):
    v = show_solutions(Transpressor(), paper_pose(), layout="overlay", viewer=viewer)
    (tmp_path / "s.html").write_text(v.static_html())
    live = screenshot(v.viewer.url(), tmp_path / "live.png")
    static = screenshot((tmp_path / "s.html").as_uri(), tmp_path / "static.png")
    viewer["ik"].delete()
    (tmp_path / "e.html").write_text(viewer.static_html())
    empty = screenshot((tmp_path / "e.html").as_uri(), tmp_path / "e.png")
    assert (np.abs(live - empty).max(axis=2) > 0.05).mean() > 0.005
    assert (np.abs(live - static).max(axis=2) > 0.05).mean() < 0.01


def test_path_animation_moves(viewer, tmp_path):
    v = show_solutions(Transpressor(), paper_pose(), layout="overlay", viewer=viewer, path=(4, 13))
    assert any("certified" in m for m in v.messages)
    html = tmp_path / "path.html"
    html.write_text(v.static_html())
    a = screenshot(html.as_uri(), tmp_path / "a.png", budget_ms=600)
    b = screenshot(html.as_uri(), tmp_path / "b.png", budget_ms=2600)
    assert (np.abs(a - b).max(axis=2) > 0.05).sum() > 200


def test_path_between_classes_is_refused_with_a_message(viewer):
    v = show_solutions(Transpressor(), paper_pose(), viewer=viewer, path=(0, 5))
    assert any("no certified path" in m for m in v.messages)


def test_cli_view_bad_input_gives_messages(tmp_path):
    r = CliRunner().invoke(main, ["view", "--path", "0", "99", "--html", str(tmp_path / "x.html"), "--no-server"])
    assert r.exit_code != 0 and "solution indices" in r.output and "Traceback" not in r.output
    r = CliRunner().invoke(main, ["view", "--xyz", "20", "0", "0", "--html", str(tmp_path / "y.html"), "--no-server"])
    assert r.exit_code == 0 and "0 solutions" in r.output and (tmp_path / "y.html").exists()
    r = CliRunner().invoke(main, ["view", "--no-server"])
    assert r.exit_code != 0 and "--html" in r.output
