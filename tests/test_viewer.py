"""The 3-D view: drawn paths are the model's paths, the scene encodes what it claims, the server
answers the explorer, and the page draws the hand in a real (headless) Chromium."""

import json
import math
import urllib.error
import urllib.request

import numpy as np
import pytest

from hand_ocp import musculotendon_paths, viewer
from hand_ocp.cli import main
from hand_ocp.reports import postures
from hand_ocp.viewer import browser, png, scene

BROWSER_MISSING = browser.unavailable()
needs_browser = pytest.mark.skipif(BROWSER_MISSING is not None, reason=f"no browser test: {BROWSER_MISSING}")


def _postures(hand, n_random=4, seed=11):
    """Rest, fist, hook and seeded random postures within the range of motion, rad (k, nq)."""
    named = postures.posture_angles(hand)
    rng = np.random.default_rng(seed)
    lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
    return np.vstack([np.zeros(hand.nq), named["fist"], named["hook"], rng.uniform(lo, hi, size=(n_random, hand.nq))])


def _drawn_lengths(hand, q, samples):
    return np.array([np.linalg.norm(np.diff(X, axis=0), axis=1).sum() for X in scene.path_polylines(hand, q, samples)])


def _chord_bound(hand, samples):
    """Upper bound of the chord deficit of one path's arcs: sum |r| phi^3 / (24 n^2), phi <= pi (flag 2 beyond)."""
    n = samples - 1
    return np.array([sum(abs(ob.radius) * math.pi**3 / (24 * n**2) for ob in p.obstacles.values()) for p in hand.muscle_paths])


def test_drawn_paths_sum_to_the_musculotendon_lengths(hand):
    """At wrapped and unwrapped postures the drawn segments add up to l_mt.

    The chords of n arc pieces fall short of the helix by at most sum |r| phi^3 / (24 n^2)
    (phi <= pi; flag 2 beyond): checked at the drawn 12 points and at 201 and 401. The
    deficit is C / n^2 + O(n^-4), so Richardson's (4 L_2000 - L_1000) / 3 equals l_mt to 1e-9 m.
    """
    Q = _postures(hand)
    flags = np.array([hand.wrapping(q) for q in Q])
    assert (flags == 1).any() and (flags == 0).any(), "the postures must include wrapped and unwrapped cylinders"
    for q in Q:
        l_mt = hand.musculotendon_length(q)
        drawn = {n: _drawn_lengths(hand, q, n) for n in (scene.ARC_SAMPLES, 201, 401)}
        for n, length in drawn.items():
            deficit = l_mt - length
            assert np.all(deficit >= -1e-12) and np.all(deficit <= _chord_bound(hand, n) + 1e-12), n
        assert np.max(np.abs((4 * drawn[401] - drawn[201]) / 3 - l_mt)) <= 1e-9  # m
        straight = ~np.array([bool(p.obstacles) for p in hand.muscle_paths])
        assert np.max(np.abs(drawn[scene.ARC_SAMPLES][straight] - l_mt[straight])) <= 1e-12  # no cylinder: the polyline is the path


def test_wrap_polyline_closed_form():
    """Points at distance 2 either side of a unit cylinder: tangent points at 60 deg, arc pi/3,
    total 2 sqrt(3) + pi/3; the arc samples lie on the cylinder; z varies linearly (Eq 3.11)."""
    import casadi as ca

    P, S = np.array([2.0, 0.0, 0.0]), np.array([-2.0, 0.0, 1.0])
    X = np.array(ca.evalf(musculotendon_paths.wrap_polyline(ca.DM(P), ca.DM(S), 1.0, 2001)))
    Q, T, wraps = musculotendon_paths.tangent_points(P, S, 1.0)
    assert wraps and np.allclose(X[:, 0], Q, atol=1e-14) and np.allclose(X[:, -1], T, atol=1e-14)
    assert np.allclose(np.hypot(X[0], X[1]), 1.0, atol=1e-14)
    assert np.allclose(np.diff(X[2]), np.diff(X[2])[0], atol=1e-14)
    planar = 2 * math.sqrt(3) + math.pi / 3
    drawn = np.linalg.norm(P - X[:, 0]) + np.linalg.norm(np.diff(X, axis=1), axis=0).sum() + np.linalg.norm(X[:, -1] - S)
    deficit = math.hypot(planar, 1.0) - drawn  # chords of 2000 pieces: at most r phi^3 / (24 n^2)
    assert 0 <= deficit <= (math.pi / 3) ** 3 / (24 * 2000**2)
    # a straight path (clear of the cylinder) is drawn straight: equally spaced points from P to S
    P2, S2 = np.array([2.0, 1.5, 0.0]), np.array([-2.0, 1.5, 0.0])
    Y = np.array(ca.evalf(musculotendon_paths.wrap_polyline(ca.DM(P2), ca.DM(S2), -1.0, 5)))
    assert np.allclose(Y, np.linspace(P2, S2, 5).T, atol=1e-15)


def test_pack_round_trip_and_limits():
    X = np.array([[0.1234567, -0.2, np.nan]])
    back = scene.unpack(scene.pack(X, "i2", 1e-5))
    assert np.all(np.abs(back[:, :2] - X[:, :2]) <= 0.5e-5 + 1e-15) and np.isnan(back[0, 2])
    assert np.array_equal(scene.unpack(scene.pack(np.arange(6.0).reshape(2, 3))), np.arange(6.0).reshape(2, 3))
    with pytest.raises(ValueError, match="do not fit int16"):
        scene.pack([0.5], "i2", 1e-5)


def test_scene_positions_are_the_models(hand):
    """Decoded bodies, markers and paths equal Hand.body_placements, marker_positions and the
    polylines to half a quantisation step; l_mt and moment arms to float32."""
    Q = _postures(hand, n_random=2)
    s = scene.build(hand, np.arange(len(Q)) * 0.01, Q)
    half = 0.5 * s["scale"] + 1e-12
    body_T = hand.body_placements(Q)
    body_p = scene.unpack(s["body_p"])
    assert all(np.max(np.abs(body_p[:, k] - body_T[n][:, :3, 3])) <= half for k, n in enumerate(s["bodies"]))
    assert np.max(np.abs(scene.unpack(s["markers"]["model"]) - hand.marker_positions(Q))) <= half
    points = scene.unpack(s["points"])
    for i, path in enumerate(s["paths"]):
        X = scene.path_polylines(hand, Q[1])[i]
        assert np.max(np.abs(points[1, path["start"] : path["start"] + path["count"]] - X)) <= half
    centres, axes = scene.unpack(s["obstacle_centre"]), scene.unpack(s["obstacle_axis"])
    k = 0
    for path in hand.muscle_paths:
        for _, ob in sorted(path.obstacles.items()):
            M = body_T[ob.body]
            assert np.max(np.abs(centres[:, k] - (M[:, :3, 3] + M[:, :3, :3] @ ob.centre))) <= half
            assert np.max(np.abs(axes[:, k] - M[:, :3, :3] @ (ob.axis / np.linalg.norm(ob.axis)))) <= 0.5 / 32767 + 1e-12
            k += 1
    assert np.allclose(scene.unpack(s["l_mt_mm"]), hand.musculotendon_length(Q) * 1e3, rtol=1e-6)
    rows, cols = np.array(s["moment_arm_pattern"]).T
    assert np.allclose(scene.unpack(s["moment_arms_mm"]), hand.moment_arms(Q)[:, rows, cols] * 1e3, rtol=1e-6, atol=1e-6)
    assert len(s["paths"]) == hand.n_paths == 47 and len(s["obstacles"]) == sum(len(p.obstacles) for p in hand.muscle_paths)


def test_scene_refuses_bad_input(hand):
    with pytest.raises(ValueError, match=r"non-finite values \(NaN or inf\)"):  # Hand's own state check
        scene.build(hand, [0.0, 0.01], np.vstack([np.zeros(hand.nq), np.full(hand.nq, np.nan)]))
    with pytest.raises(ValueError, match=r"activation must have shape \(1, 47\)"):
        scene.build(hand, [0.0], np.zeros((1, hand.nq)), activations=np.zeros((1, 3)))
    with pytest.raises(ValueError, match="experimental markers must have shape"):
        scene.build(hand, [0.0], np.zeros((1, hand.nq)), experimental_markers=np.zeros((1, 2, 3)))


def test_activations_file_must_be_of_the_motion(hand, tmp_path):
    from hand_ocp import io

    t = np.arange(6) * 0.01
    good = io.write_storage(tmp_path / "a.sto", t, {n: np.full(6, 0.2) for n in hand.path_names})
    assert np.allclose(viewer.files.read_activations(good, hand, t), 0.2)
    with pytest.raises(ValueError, match="are not the motion's"):
        viewer.files.read_activations(good, hand, t * 2)
    partial = io.write_storage(tmp_path / "b.sto", t, {n: np.zeros(6) for n in hand.path_names[1:]})
    with pytest.raises(ValueError, match="no column for the path"):
        viewer.files.read_activations(partial, hand, t)
    high = io.write_storage(tmp_path / "c.sto", t, {n: np.full(6, 1.5) for n in hand.path_names})
    with pytest.raises(ValueError, match=r"outside \[0, 1\]"):
        viewer.files.read_activations(high, hand, t)


def test_export_is_one_self_contained_file(hand, tmp_path):
    out = viewer.export_html(hand, tmp_path / "view.html", q=_postures(hand, n_random=0), title="a </script> title")
    text = out.read_text()
    assert "__SCENE__" not in text and "<script src" not in text and "http://" not in text.split('id="scene"')[0]
    data = json.loads(text.split('<script type="application/json" id="scene">')[1].split("</script>")[0])
    assert data["format"] == scene.FORMAT and data["live"] is False and data["title"] == "a </script> title"
    assert not list(tmp_path.glob(".*tmp*")), "no temporary file is left"


def test_cli_view_html_and_its_errors(tmp_path, capsys):
    assert main(["view", "--html", str(tmp_path / "rest.html")]) == 0
    assert "1 frame(s), 47 paths" in capsys.readouterr().out
    assert main(["view", "--activations", str(tmp_path / "x.sto"), "--html", str(tmp_path / "bad.html")]) == 2
    assert "needs the motion it was estimated on" in capsys.readouterr().err
    assert main(["view", "--motion", "m.mot", "--markers", "x.trc", "--html", str(tmp_path / "bad.html")]) == 2
    assert "not both" in capsys.readouterr().err
    assert not (tmp_path / "bad.html").exists()


def _get(url):
    """``(status, body text)`` of a GET, error statuses included; the connection is closed."""
    try:
        with urllib.request.urlopen(url, timeout=30) as response:
            return response.status, response.read().decode()
    except urllib.error.HTTPError as err:
        with err:
            return err.code, err.read().decode()


def test_server_answers_the_explorer_and_refuses_bad_postures(hand, tmp_path):
    with viewer.show(hand) as v:
        code, home = _get(v.url)
        assert code == 200 and '"live":true' in home
        q = postures.posture_angles(hand)["fist"]
        code, body = _get(v.url + "pose?q=" + ",".join(f"{x:.17g}" for x in q))
        pose = json.loads(body)
        assert code == 200 and np.allclose(scene.unpack(pose["q_deg"])[0], np.degrees(q), atol=1e-4)
        assert np.allclose(scene.unpack(pose["l_mt_mm"])[0], hand.musculotendon_length(q) * 1e3, rtol=1e-6)
        for query, message in (("", "missing q"), ("q=1,2", "needs 26 finite"), ("q=" + ",".join(["3.0"] * hand.nq), "outside the range of motion")):
            code, body = _get(v.url + "pose?" + query)
            assert code == 400 and message in body
        assert _get(v.url + "nothing")[0] == 404
        saved = v.export_html(tmp_path / "same.html").read_text()
        assert json.loads(saved.split('id="scene">')[1].split("</script>")[0])["live"] is False


def test_picture_is_written(hand, tmp_path):
    out = viewer.picture(hand, postures.posture_angles(hand)["fist"], tmp_path / "fist.png")
    import matplotlib.image

    img = matplotlib.image.imread(out)
    assert img.shape[0] > 300 and (np.abs(img[..., :3] - np.array([250, 250, 248]) / 255).sum(axis=-1) > 0.1).mean() > 0.02


# -- in a real browser ------------------------------------------------------------------------
def _bone_pixels(hand, q, cam):
    """Screen pixels of every bone's midpoint, projected here with the page's camera (not the page's code)."""
    T = hand.body_placements(q)
    V, target = np.array(cam["V"]), np.array(cam["target"])
    mids = np.array([0.5 * (T[a][:3, 3] + T[b][:3, 3]) for a, b, _ in scene.bones(hand)])
    return png.project(mids, V, target, cam["scale"], (cam["cx"], cam["cy"]))[:, :2]


def _drawn_at(pixels, xy, background, radius=1):
    """Whether each pixel (with its neighbours within ``radius``) differs from the background."""
    out = []
    for x, y in np.rint(xy).astype(int):
        patch = pixels[max(y - radius, 0) : y + radius + 1, max(x - radius, 0) : x + radius + 1].astype(int)
        out.append(patch.size > 0 and bool((np.abs(patch - background).sum(axis=-1) > 30).any()))
    return np.array(out)


def _check_hand_is_drawn(hand, pg, q):
    pixels = browser.canvas_pixels(pg)
    background = np.array([250, 250, 248])
    assert np.array_equal(pixels[2, 2], background), "the corner must be the page's background"
    xy = _bone_pixels(hand, q, pg.evaluate("handView.camera()"))
    drawn = _drawn_at(pixels, xy, background)
    assert drawn.all(), f"bones not drawn where they project: {np.nonzero(~drawn)[0].tolist()}"
    blank = (np.abs(pixels.astype(int) - background).sum(axis=-1) <= 30).mean()
    assert blank > 0.5, f"only {blank:.0%} of the canvas is background: the check would pass on a filled canvas"
    return pixels


def _slow_motion(hand, frames=1000):
    q_fist = postures.posture_angles(hand)["fist"]
    s = np.sin(np.linspace(0, np.pi, frames))[:, None] ** 2
    return np.arange(frames) / 100.0, s * q_fist


@needs_browser
def test_live_view_draws_the_hand_moves_with_the_slider_and_plays_fast(hand):
    t, Q = _slow_motion(hand)
    with viewer.show(hand, Q, t) as v, browser.open_page(v.url) as pg:
        first = _check_hand_is_drawn(hand, pg, Q[0])
        pg.locator("#time").fill("500")
        assert pg.evaluate("handView.frame()") == 500
        middle = _check_hand_is_drawn(hand, pg, Q[500])
        changed = (np.abs(first.astype(int) - middle.astype(int)).sum(axis=-1) > 30).mean()
        assert changed > 0.005, f"moving the slider to a fist changed only {changed:.2%} of the pixels"
        pg.evaluate("handView.play(true)")
        pg.wait_for_timeout(2500)
        stats = pg.evaluate("handView.stats()")
        pg.evaluate("handView.play(false)")
        assert stats["playSeconds"] > 2.0 and stats["fps"] >= 20.0, f"playback of 1000 frames at {stats['fps']:.1f} frames/s (>= 20 required)"
        assert not pg.errors


@needs_browser
def test_exported_file_opened_from_disk_draws_the_hand(hand, tmp_path):
    t, Q = _slow_motion(hand, frames=50)
    out = viewer.export_html(hand, tmp_path / "view.html", q=Q, t=t)
    with browser.open_page(out.resolve().as_uri()) as pg:
        first = _check_hand_is_drawn(hand, pg, Q[0])
        pg.locator("#time").fill("25")
        later = _check_hand_is_drawn(hand, pg, Q[25])
        assert (np.abs(first.astype(int) - later.astype(int)).sum(axis=-1) > 30).mean() > 0.005
        assert pg.locator("input.joint").count() == 0, "an exported file has no joint sliders (no server)"


@needs_browser
def test_explorer_sliders_ask_the_server_for_the_posture(hand):
    with viewer.show(hand) as v, browser.open_page(v.url) as pg:
        before = browser.canvas_pixels(pg)
        pg.locator("#joint-index_mcp_flex").fill("80")
        pg.wait_for_function("Math.abs(+document.getElementById('q%d').textContent - 80) < 0.6" % hand.joint_names.index("index_mcp_flex"), timeout=30000)
        q = np.zeros(hand.nq)
        q[hand.joint_names.index("index_mcp_flex")] = math.radians(80)
        after = _check_hand_is_drawn(hand, pg, q)
        assert (np.abs(before.astype(int) - after.astype(int)).sum(axis=-1) > 30).mean() > 0.002


def test_cli_view_serves_until_ctrl_c():
    """``hand-ocp view --no-browser`` prints its address, serves the page, and a Ctrl-C ends it with exit 0."""
    import signal
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "hand_ocp.cli", "view", "--no-browser"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert "hand_ocp view at http://127.0.0.1:" in line, line + proc.stderr.read()
        url = line.split(" at ")[1].split()[0]
        code, body = _get(url)
        assert code == 200 and 'id="scene"' in body
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.stdout.close()
        proc.stderr.close()
    assert proc.returncode == 0 and "viewer stopped" in out, err


def test_docs_examples_run(tmp_path, monkeypatch):
    """The python example of docs/viewer.md runs as written (in a scratch folder)."""
    import re
    from pathlib import Path

    doc = Path(__file__).resolve().parents[1] / "docs" / "viewer.md"
    blocks = re.findall(r"```python\n(.*?)```", doc.read_text(), flags=re.S)
    assert blocks
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, str(doc), "exec"), {})
    assert (tmp_path / "fist.html").exists() and (tmp_path / "fist.png").exists()
    for name in ("viewer_rest.png", "viewer_fist.png"):
        assert (doc.parent / name).stat().st_size > 20_000, f"docs/{name} (make screenshots) is missing"


def test_measured_markers_are_drawn_in_the_base_frame(hand):
    """Markers synthesised with a moving base come back onto the model's markers through
    ``markers_in_base`` (to round-off), in marker-set order, NaN where a marker is absent."""
    from hand_ocp.kinematics import chains

    Q = _postures(hand, n_random=1)
    poses = np.tile(np.eye(4), (len(Q), 1, 1))
    poses[:, :3, :3] = chains.rotation(np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]), 0.4 * np.arange(len(Q)) + 0.2)
    poses[:, :3, 3] = np.column_stack([0.1 * np.arange(len(Q)), np.full(len(Q), -0.2), np.full(len(Q), 0.05)])
    data = hand.synthesize_markers(Q, base_pose=poses)
    names = list(data.names)
    dropped = names.pop(3)
    X = np.delete(data.positions, 3, axis=1)
    local = viewer.files.markers_in_base(hand, names, X, poses)
    model = hand.marker_positions(Q)
    k = [m.name for m in hand.marker_set].index(dropped)
    assert np.all(np.isnan(local[:, k]))
    keep = np.arange(len(hand.marker_set)) != k
    assert np.max(np.abs(local[:, keep] - model[:, keep])) <= 1e-12  # m


def test_cli_view_of_markers_fits_them_and_draws_the_errors(hand, tmp_path, capsys):
    from hand_ocp import io

    Q = np.linspace(np.zeros(hand.nq), postures.posture_angles(hand)["hook"], 6)
    data = hand.synthesize_markers(Q, noise=0.0005, seed=3)
    trc = io.write_trc(tmp_path / "m.trc", data.names, data.positions, data.rate)
    out = tmp_path / "m.html"
    assert main(["view", "--markers", str(trc), "--html", str(out)]) == 0, capsys.readouterr().err
    text = out.read_text()
    s = json.loads(text.split('<script type="application/json" id="scene">')[1].split("</script>")[0])
    measured, model = scene.unpack(s["markers"]["experimental"]), scene.unpack(s["markers"]["model"])
    error = np.linalg.norm(measured - model, axis=-1)
    assert np.isfinite(error).all() and 1e-5 < np.median(error) < 3e-3  # noise 0.5 mm per axis: errors of about a millimetre


# -- an imported model's wrap objects ------------------------------------------------------------
@pytest.fixture(scope="module")
def arm():
    from hand_ocp import Hand
    from hand_ocp.data import osim_model

    return Hand.from_osim(osim_model("arm26"))


def test_projected_ellipse_is_the_shadow_of_the_ellipsoid():
    """Closed forms (a sphere: a circle of radius r; seen along a principal axis: the other
    two semi-axes) and, for a seeded random pose, the extent of 20000 surface points projected
    along each screen direction equals the ellipse's support function (to the sampling's 1e-3)."""
    V = png.view_matrix({"right": [1.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]}, yaw=0.0, pitch=0.0)
    axes, _ = scene.projected_ellipse(np.zeros(3), np.eye(3), [0.02] * 3, V, 1000.0)
    np.testing.assert_allclose(axes, [20.0, 20.0], rtol=0, atol=1e-9)
    axes, angle = scene.projected_ellipse(np.zeros(3), np.eye(3), [0.01, 0.03, 0.05], V, 1000.0)
    np.testing.assert_allclose(axes, [30.0, 10.0], rtol=0, atol=1e-9)
    assert abs(abs(angle) - math.pi / 2) < 1e-12  # the major axis is screen-vertical
    rng = np.random.default_rng(5)
    Rq, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    V = png.view_matrix({"right": [1.0, 0.0, 0.0], "up": [0.0, 0.0, 1.0]})
    radii = np.array([0.035, 0.02, 0.012])
    axes, angle = scene.projected_ellipse(np.zeros(3), Rq, radii, V, 1.0)
    u = rng.normal(size=(20000, 3))
    X = (Rq @ (radii * (u / np.linalg.norm(u, axis=1, keepdims=True))).T).T
    screen = np.column_stack([X @ V[0], -(X @ V[1])])  # y down, as the page draws
    for phi in np.linspace(0, np.pi, 7):
        d = np.array([np.cos(phi), np.sin(phi)])
        local = np.array([np.cos(phi - angle), np.sin(phi - angle)])  # d in the ellipse's own axes
        support = math.hypot(axes[0] * local[0], axes[1] * local[1])
        assert abs((screen @ d).max() - support) <= 1e-3 * radii.max(), phi


def test_an_imported_models_wrap_objects_are_in_the_scene_where_the_model_puts_them(arm, tmp_path):
    """Each of arm26's four wrap objects once, with the file's shape (TRI r = 16 mm,
    TRIlongglen r = 3 mm; TRIlonghh 35 x 20 x 20 mm, BIClonghh 25 x 20 x 20 mm), at the pose
    the Pinocchio placements give, to half a quantisation step; and the picture is written."""
    q = np.array([[0.3, 0.5], [1.2, 1.8]])
    s = scene.build(arm, np.array([0.0, 0.1]), q)
    shapes = {w["name"]: (w["kind"], w["radii"]) for w in s["wraps"]}
    assert shapes == {"TRI": ("cylinder", [0.016, 0.016, 0.0]), "TRIlongglen": ("cylinder", [0.003, 0.003, 0.0]),
                      "TRIlonghh": ("ellipsoid", [0.035, 0.02, 0.02]), "BIClonghh": ("ellipsoid", [0.025, 0.02, 0.02])}  # fmt: skip
    C, R = scene.unpack(s["wrap_centre"]), scene.unpack(s["wrap_rotation"])
    T = arm.body_placements(q)
    for j, ob in enumerate(scene.wrap_objects(arm)):
        M = T[ob.body]
        assert np.abs(C[:, j] - (M[:, :3, 3] + M[:, :3, :3] @ ob.translation)).max() <= 0.5 * s["wrap_centre"]["scale"] + 1e-12
        assert np.abs(R[:, j] - (M[:, :3, :3] @ ob.rotation).reshape(2, 9)).max() <= 0.5 / 32767 + 1e-12
    assert viewer.picture(arm, q[1], tmp_path / "arm.png").stat().st_size > 0


@needs_browser
def test_the_page_draws_an_imported_models_wrap_objects_where_they_project(arm, tmp_path):
    """Toggling the wrap surfaces changes the pixels along each cylinder's axis to 0.45 of its
    length either side, and within 0.9 of an ellipsoid's shadow's semi-axes (projected here,
    not by the page's code), and leaves those at 1.25 of the major one, outside every shadow, as
    they were. Only pixels where nothing else is drawn are compared (a path in front hides a
    surface); each object must have such pixels on both sides. Beside a cylinder, 3 px off its
    drawn width at 0.2, 0.5 and 0.8 of its length, the pixels are as they were."""
    q = np.array([[0.6, 1.2]])
    out = viewer.export_html(arm, tmp_path / "arm.html", q=q, t=np.array([0.0]))
    with browser.open_page(out.resolve().as_uri()) as pg:
        on = browser.canvas_pixels(pg)
        pg.locator("#show-cylinders").uncheck()
        off = browser.canvas_pixels(pg)
        cam = pg.evaluate("handView.camera()")
        assert not pg.errors
    background = np.array([250, 250, 248])
    V, target, centre, sc = np.array(cam["V"]), np.array(cam["target"]), (cam["cx"], cam["cy"]), cam["scale"]
    g = scene.geometry(arm, q)

    def at(img, xy):
        return img[int(round(xy[1])), int(round(xy[0]))].astype(int)

    def free(xy):  # nothing but the wrap surfaces is drawn there
        return np.abs(at(off, xy) - background).sum() <= 30

    def changed(xy):
        return np.abs(at(on, xy) - at(off, xy)).sum() > 30

    def on_segment(xy, A, B, half_width):
        t = np.clip(np.dot(xy - A, B - A) / max(np.dot(B - A, B - A), 1e-12), 0, 1)
        return np.linalg.norm(A + t * (B - A) - xy) <= half_width

    bars, ellipses = [], []  # as drawn: (name, end, end, half width px), (name, centre, semi-axes, major, minor)
    for k, ob in enumerate(scene.wrap_objects(arm)):
        kind, radii, length = scene.wrap_shape(ob)
        c, R = g["wraps"][0, k, :3], g["wraps"][0, k, 3:].reshape(3, 3)
        if kind == "cylinder":
            bars.append((ob.name, *(png.project(c + e * 0.5 * length * R[:, 2], V, target, sc, centre)[:2] for e in (-1, 1)), radii[0] * sc))
        else:
            axes, angle = scene.projected_ellipse(c, R, radii, V, sc)
            ellipses.append((ob.name, png.project(c, V, target, sc, centre)[:2], axes, np.array([np.cos(angle), np.sin(angle)]), np.array([-np.sin(angle), np.cos(angle)])))

    def under_another(xy, name):  # within 2 px of another object's drawing
        return any(on_segment(xy, A, B, w + 2) for n, A, B, w in bars if n != name) or any(
            math.hypot(np.dot(xy - C, m) / (a[0] + 2), np.dot(xy - C, v) / (a[1] + 2)) <= 1 for n, C, a, m, v in ellipses if n != name)

    sides, beside_tested = {}, 0
    for k, ob in enumerate(scene.wrap_objects(arm)):
        c, R = g["wraps"][0, k, :3], g["wraps"][0, k, 3:].reshape(3, 3)
        C = png.project(c, V, target, sc, centre)[:2]
        kind, radii, length = scene.wrap_shape(ob)
        if kind == "cylinder":
            points = {side: [png.project(c + side * f * length * R[:, 2], V, target, sc, centre)[:2] for f in np.linspace(0.05, 0.45, 9)] for side in (-1, 1)}
            A, B = png.project(c - 0.5 * length * R[:, 2], V, target, sc, centre)[:2], png.project(c + 0.5 * length * R[:, 2], V, target, sc, centre)[:2]
            normal = np.array([-(B - A)[1], (B - A)[0]]) / np.linalg.norm(B - A)
            for side in (-1, 1):  # 3 px beside it, clear of every other object: as it was
                for f in (-0.3, 0.0, 0.3):
                    beside = A + (0.5 + f) * (B - A) + side * (radii[0] * sc + 3) * normal
                    if free(beside) and not under_another(beside, ob.name):
                        beside_tested += 1
                        assert not changed(beside), (ob.name, "beside", side, f)
        else:
            axes, angle = scene.projected_ellipse(c, R, radii, V, sc)
            major, minor = np.array([np.cos(angle), np.sin(angle)]), np.array([-np.sin(angle), np.cos(angle)])
            points = {side: [C + side * f * a * d for f in np.linspace(0.1, 0.9, 9) for a, d in zip(axes, (major, minor))] for side in (-1, 1)}
        for side, pts in points.items():
            tested = [xy for xy in pts if free(xy)]
            sides[(ob.name, side)] = len(tested)
            assert all(changed(xy) for xy in tested), (ob.name, side)
    assert min(sides.values()) >= 1 and beside_tested >= 2, (sides, beside_tested)
    for name, C, axes, major, _ in ellipses:
        for side in (-1, 1):
            outside = C + side * 1.25 * axes[0] * major
            if free(outside) and not under_another(outside, name):
                assert not changed(outside), (name, "outside", side)
