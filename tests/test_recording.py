"""The Rerun recordings read back: what a user opens, against the stored results and the
engine's own output."""

from collections import defaultdict

import numpy as np
import pandas as pd
import pytest
from rerun.chunk import RrdReader
from shapes import FRAMES, TINY
from test_study import experiment

import tmem
from tmem.metrics import HEADLINE
from tmem.scenario import Scenario
from tmem.study import BatchRunner, run_study
from tmem.viz.recording import IRREGULARITY_SCALE, TRACK_SCALE, sweep_axis


def read_rrd(path) -> tuple[dict, list[str]]:
    """``({entity: {column: values}}, blueprint texts)`` of a recording: every chunk's
    columns concatenated per entity (static chunks under ``"static"`` keys), and the
    strings the embedded blueprint holds (view names, timeline)."""
    reader = RrdReader(path)
    data = defaultdict(lambda: defaultdict(list))
    for chunk in reader.stream().to_chunks():
        prefix = "static " if chunk.is_static else ""
        for name, values in chunk.to_record_batch().to_pydict().items():
            data[chunk.entity_path][prefix + name] += values
    texts = []
    for store in reader.blueprints():
        for chunk in reader.stream(store=store).to_chunks():
            for values in chunk.to_record_batch().to_pydict().values():
                texts += [str(v) for v in values]
    return data, texts


def bars(tensor) -> list:
    """The bar heights of a logged ``BarChart`` value (a one-element list of tensors)."""
    return tensor[0]["buffer"]


def seconds(values) -> np.ndarray:
    return np.array([pd.Timedelta(v).total_seconds() for v in values])


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("study")
    cfg = tmem.load_config([*TINY, "n_realisations=5", "record=[0,3]", f"frames={FRAMES}"])
    scenario = Scenario.from_config(cfg)
    run_study(scenario, run_dir, progress=False)
    return scenario, run_dir, read_rrd(run_dir / "recording.rrd")


@pytest.mark.xdist_group("recorded_study")  # one worker runs the fixture once
def test_study_recording_entities_and_blueprint(study):
    scenario, run_dir, (data, blueprint) = study
    for r in (0, 3):
        for path in ("layers/rail", "layers/slab", "layers/base", "layers/pads", "layers/wheels",
                     "irregularity/z", "irregularity/wheels"):  # fmt: skip
            assert f"/track/{r}/{path}" in data, path
        for name in ("contact_force", "rail_under_wheel", "wheel_displacement", "irregularity",
                     "carbody_bounce", "carbody_pitch", "carbody_acceleration"):  # fmt: skip
            assert f"/records/{r}/{name}" in data, name
        assert {f"/irregularity/{r}/profile", f"/irregularity/{r}/psd"} <= set(data)
    for m in HEADLINE:
        assert {f"/distributions/{m}", f"/metrics/{m}", f"/running/{m}"} <= set(data)
    assert "/summary" in data
    # The default layout: the moving track, the series views by quantity, the
    # distributions and the summary, on the time timeline.
    joined = "\n".join(blueprint)
    for name in ("moving track, realisation 0", "irregularity under the train",
                 "contact force (kN)", "carbody acceleration (m/s^2)", "irregularity PSD",
                 "contact_force_max (kN): histogram", "summary", "time"):  # fmt: skip
        assert name in joined, name


@pytest.mark.xdist_group("recorded_study")  # one worker runs the fixture once
def test_study_recording_series_equal_the_stored_records(study):
    scenario, run_dir, (data, _) = study
    plan = scenario.plan
    record = pd.read_parquet(run_dir / "records" / "realisation_00003.parquet")
    force = data["/records/3/contact_force"]
    # Every recorded step on both timelines: time (s) and distance (mm since the window).
    assert len(force["time"]) == len(record) == len(plan.recorded_steps)
    np.testing.assert_allclose(seconds(force["time"]), record["t"], rtol=0, atol=1e-9)
    travelled = np.rint((plan.speed * record["t"] - plan.lead_in) * 1e3)
    np.testing.assert_array_equal(force["distance"], travelled)
    assert 0 <= travelled[0] <= np.ceil(plan.speed * plan.dt * 1e3)  # the first step in it
    cols = [f"contact_force_{j}" for j in range(1, 5)]
    np.testing.assert_allclose(np.array(force["Scalars:scalars"]), record[cols] * 1e-3, rtol=1e-15)
    assert force["static SeriesLines:names"][0] == [f"wheel {j}" for j in range(1, 5)]
    acc = data["/records/3/carbody_acceleration"]
    np.testing.assert_allclose(np.ravel(acc["Scalars:scalars"]), record["carbody_acceleration"])
    # The running mean ends on the mean of every realisation.
    rows = pd.read_parquet(run_dir / "realisations.parquet")
    running = np.array(data["/running/contact_force_max"]["Scalars:scalars"])
    assert running[-1, 0] == pytest.approx(rows["contact_force_max"].mean() * 1e-3, rel=1e-12)
    counts = bars(data["/distributions/contact_force_max"]["static BarChart:values"][0])
    assert sum(counts) == len(rows) == 5


@pytest.mark.xdist_group("recorded_study")  # one worker runs the fixture once
def test_study_recording_frames_equal_the_engine_profiles(study):
    scenario, run_dir, (data, _) = study
    result = BatchRunner(scenario).run([3]).records[3]
    frames = pd.read_parquet(run_dir / "records" / "frames_00003.parquet")
    nodes = scenario.model.track.nodes
    assert len(frames) == FRAMES * len(nodes)
    for i, layer in enumerate(("rail", "slab", "base")):
        stored = frames[layer].to_numpy().reshape(FRAMES, -1)
        np.testing.assert_array_equal(stored, result.frames[:, i])  # the same engine, bits
        logged = data[f"/track/3/layers/{layer}"]
        np.testing.assert_allclose(seconds(logged["time"]), result.frame_t, atol=1e-9)
        strips = np.array([row[0] for row in logged["LineStrips2D:strips"]])  # [frame, node, 2]
        np.testing.assert_allclose(strips[..., 0], np.broadcast_to(nodes, stored.shape), atol=1e-4)
        # Scene units of 0.1 mm, downward positive (float32 in the recording).
        np.testing.assert_allclose(strips[..., 1], -TRACK_SCALE * stored, rtol=1e-6, atol=1e-6)
    # The pads between rail and slab: as many per frame as the track has at that time.
    pads = data["/track/3/layers/pads"]["LineStrips2D:strips"]
    track = scenario.model.track
    assert [len(p) for p in pads] == [len(track.pad_positions(t)) for t in result.frame_t]
    # The wheels on the irregularity, at the recorded irregularity under them.
    record = pd.read_parquet(run_dir / "records" / "realisation_00003.parquet")
    at = np.searchsorted(record["t"], result.frame_t)
    z = record[[f"irregularity_{j}" for j in range(1, 5)]].to_numpy()[at]
    wheels = np.array(data["/track/3/irregularity/wheels"]["Points2D:positions"])
    np.testing.assert_allclose(wheels[..., 1], -IRREGULARITY_SCALE * z, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(wheels[..., 0], np.broadcast_to(scenario.model.wheel_positions,
                                                               z.shape), atol=1e-6)  # fmt: skip
    psd = np.ravel(data["/irregularity/3/psd"]["static EncodedImage:blob"][0])
    assert bytes(psd[:8].astype(np.uint8)) == b"\x89PNG\r\n\x1a\n"


def test_sweep_axis_is_the_swept_values():
    assert sweep_axis([20e6, 60e6]) == ("", pytest.approx(np.array([20_000_000, 60_000_000])))
    suffix, x = sweep_axis([25, 63.2, 90])
    assert suffix == " x10" and x.tolist() == [250, 632, 900]
    assert sweep_axis(["chinese", "german_low"])[0] is None


def test_two_key_sweep_recording_draws_curves_against_the_swept_value(tmp_path):
    grid = ["-m", "track.subgrade.k=20e6,60e6", "irregularity.percentile=25,75"]
    proc = experiment(*grid, *TINY, "n_realisations=3", "record=[]", f"hydra.sweep.dir={tmp_path}")
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(tmp_path / "sweep.csv")
    data, blueprint = read_rrd(tmp_path / "sweep.rrd")
    for percentile in (25, 75):
        points = table[table["irregularity.percentile"] == percentile].sort_values(
            "track.subgrade.k"
        )
        curve = data[f"/sweep/contact_force_max/percentile_{percentile}"]
        # x: the swept key's values, on a timeline named after it.
        assert curve["track.subgrade.k"] == [20_000_000, 60_000_000]
        values = np.array(curve["Scalars:scalars"])
        for k, stat in enumerate(("mean", "ci_low", "ci_high")):
            expected = points[f"contact_force_max/{stat}"].to_numpy() * 1e-3
            np.testing.assert_allclose(values[:, k], expected, rtol=1e-12)
        hist = data[f"/histograms/contact_force_max/percentile_{percentile}"]
        assert hist["track.subgrade.k"] == [20_000_000, 60_000_000]
        assert [sum(bars(c)) for c in hist["BarChart:values"]] == [3, 3]
    joined = "\n".join(blueprint)
    assert "contact_force_max (kN): mean (thick), 95 % interval, against track.subgrade.k" in joined
    assert "grid points" in joined
