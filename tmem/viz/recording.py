"""Rerun recordings (``.rrd``, open with ``rerun FILE``) of a job and of a sweep, each with
the default layout (blueprint) it opens on.

A job's ``recording.rrd``, for each recorded realisation ``<i>``:

- ``track/<i>/layers/{rail,slab,base,pads,wheels}``: the moving-element view, the
  deflection of the three layers along ``r`` (m, frame moving with the train) in scene
  units of 0.1 mm, downward positive (a 2D view's y points down, so the track bends down
  as it does), the pads between rail and slab and the wheels on the rail, on the
  ``time`` and ``distance`` timelines; ``track/<i>/irregularity/{z,wheels}``: the
  irregularity under the train (mm, upward drawn up) and the wheels on it;
- ``records/<i>/<quantity>``: the time series, one entity per quantity with one named
  series per wheel (contact force kN; rail under the wheel, wheel and irregularity mm)
  and the car body's bounce (mm), pitch (mrad) and acceleration (m/s^2);
- ``irregularity/<i>/profile`` (along the ground ``x``, mm, upward drawn up) and
  ``irregularity/<i>/psd`` (an image: the one-sided Welch PSD against the configured
  spectrum, log-log);

and for the study: ``distributions/<metric>`` (histogram of the realisations, display
units of :data:`tmem.metrics.HEADLINE`), ``metrics/<metric>`` (value per realisation)
and ``running/<metric>`` (running mean and its interval) on the ``realisation``
timeline, and ``summary`` (Markdown). Timelines: ``time`` (s), ``distance`` (mm
travelled since the start of the window; Rerun's sequence timelines are integers),
``realisation``. The stored data (parquet) stay in SI units.

A sweep's ``sweep.rrd``: ``sweep/<metric>/<curve>`` holds the mean and interval of a
headline metric on a timeline named after the swept key (its values, see
:func:`sweep_axis`), one curve per value of the other varying keys;
``histograms/<metric>/<curve>`` the realisations' histogram at each grid point; ``grid``
the table.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pandas as pd
import rerun as rr
import rerun.blueprint as rrb

from tmem import stats
from tmem.metrics import HEADLINE
from tmem.result import CARBODY, LAYERS
from tmem.store import Store, atomic_write, input_columns

APPLICATION = "tmem"
#: Display scale and unit of each recorded time series (SI values times the scale).
SERIES_UNITS = {
    "contact_force": (1e-3, "kN"),
    "rail_under_wheel": (1e3, "mm"),
    "wheel_displacement": (1e3, "mm"),
    "irregularity": (1e3, "mm"),
    "carbody_bounce": (1e3, "mm"),
    "carbody_pitch": (1e3, "mrad"),
    "carbody_acceleration": (1.0, "m/s^2"),
}
#: Scene units of the 2D views: 0.1 mm of track deflection, 1 mm of irregularity (a 2D
#: view keeps one scale on both axes; r and x are in m).
TRACK_SCALE, IRREGULARITY_SCALE = 1e4, 1e3
LAYER_COLOURS = {"rail": (220, 60, 50), "slab": (90, 140, 210), "base": (160, 120, 60)}
WHEEL_COLOURS = [
    (230, 159, 0),
    (86, 180, 233),
    (0, 158, 115),
    (204, 121, 167),
    (213, 94, 0),
    (0, 114, 178),
]
BINS = 30


def _time_columns(t, distance=None) -> list:
    """Index columns: ``time`` (s) and, given ``distance`` (m), ``distance`` (mm)."""
    columns = [rr.TimeColumn("time", duration=np.asarray(t, dtype=float))]
    if distance is not None:
        mm = np.rint(np.asarray(distance, dtype=float) * 1e3).astype(np.int64)
        columns.append(rr.TimeColumn("distance", sequence=mm))
    return columns


def _sequence(timeline: str, index) -> list:
    return [rr.TimeColumn(timeline, sequence=np.asarray(index, dtype=np.int64))]


def _scalars(rec, path: str, indexes, values, names=None, colours=None) -> None:
    """``values`` (``[n]`` or ``[n, series]``) on ``indexes``; named series if given."""
    rec.send_columns(path, indexes=indexes, columns=rr.Scalars.columns(scalars=values))
    if names is not None:
        rec.log(path, rr.SeriesLines(names=names, colors=colours), static=True)


def markdown_table(frame: pd.DataFrame) -> str:
    cols = list(frame.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for row in frame.itertuples(index=False):
        lines.append(
            "| " + " | ".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in row) + " |"
        )
    return "\n".join(lines)


def save_recording(path: Path, log, blueprint) -> Path:
    """Log into a fresh recording with ``blueprint`` as its default layout and write it
    to ``path`` atomically."""

    def write(tmp):
        rec = rr.RecordingStream(APPLICATION)
        rec.set_log_time_enabled(False)  # the recordings' timelines are the physics' only
        rec.save(tmp, default_blueprint=blueprint)
        log(rec)
        rec.flush()
        rec.disconnect()

    atomic_write(path, write)
    return path


def _label(metric: str) -> str:
    return f"{metric} ({HEADLINE[metric][1]})"


def _histogram(values: np.ndarray) -> rr.BarChart:
    counts, edges = np.histogram(values, bins=min(BINS, max(5, len(values) // 5)))
    return rr.BarChart(counts, abscissa=0.5 * (edges[:-1] + edges[1:]), widths=np.diff(edges))


def text_document(text: str) -> rr.TextDocument:
    return rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN)


# -- one job ------------------------------------------------------------------------------
def write_study_recording(run_dir, rows, summary, point: dict, confidence: float = 0.95):
    """``recording.rrd`` of the job in ``run_dir`` from its store, with the stored
    ``rows`` and ``summary`` (running ``confidence`` intervals)."""
    store = Store.open(run_dir)
    records = store.recorded()
    frames = store.recorded_extra("frames")
    samples = store.recorded_extra("irregularity")
    scene = store.scene()
    metrics = [m for m in HEADLINE if m in rows.columns]

    def log(rec):
        log_records(rec, records, frames, samples, scene)
        _log_distributions(rec, rows, metrics, confidence)
        title = "tmem study" + (f" at {point}" if point else "")
        lines = [f"# {title}", ""]
        if scene is not None:
            lines += [*scene[0]["description"], f"- {len(rows)} realisations", ""]
        lines += _own_inputs(rows, sorted(records), point)
        lines.append(markdown_table(_headline_table(summary, confidence)))
        lines += ["", "Every statistic of every metric: `summary.csv` (SI units)."]
        rec.log("summary", text_document("\n".join(lines)), static=True)

    blueprint = study_blueprint(sorted(records), frames, samples, metrics, scene)
    return save_recording(Path(run_dir) / "recording.rrd", log, blueprint)


def _own_inputs(rows: pd.DataFrame, recorded, point: dict) -> list[str]:
    """Lines naming the recorded realisations' own values of the uncertain keys (the
    rows' columns named by a dotted key that is no grid coordinate), if any."""
    inputs = input_columns(rows, point)
    shown = rows[rows["realisation"].isin(recorded)] if inputs else rows.iloc[:0]
    lines = [f"- realisation {int(r['realisation'])}: "
             + ", ".join(f"{k} = {r[k]:.4g}" for k in inputs)
             for r in shown.to_dict("records")]  # fmt: skip
    return [*lines, ""] if lines else []


def _headline_table(summary: pd.DataFrame, confidence: float) -> pd.DataFrame:
    """Mean and interval of the headline metrics (display units) and of the scenario
    statistics (the thesis's reduction rate, exceedance fractions)."""
    out = []
    for rec in summary.to_dict("records"):
        m = rec["metric"]
        if m in HEADLINE:
            scale, unit = HEADLINE[m]
        elif m.startswith(("wheel_load", "unloading_rate_above")):
            scale, unit = 1.0, "-"
        else:
            continue
        level = f"{100 * confidence:g} %"
        out.append(
            {
                "metric": f"{m} ({unit})",
                "mean": rec["mean"] * scale,
                f"{level} low": rec.get("ci_low", np.nan) * scale,
                f"{level} high": rec.get("ci_high", np.nan) * scale,
            }
        )
    return pd.DataFrame(out)


def _series_columns(series: pd.DataFrame, name: str) -> list[str]:
    if name in series.columns:  # one car's car-body series
        return [name]
    return [c for c in series.columns if c.startswith(f"{name}_")]


def _log_series(rec, r: int, series: pd.DataFrame, distance, label: str = "") -> None:
    """Record ``r``'s time series; each series named by its wheel, after ``label``."""
    indexes = _time_columns(series["t"], distance)
    for name, (scale, _) in SERIES_UNITS.items():
        cols = _series_columns(series, name)
        if not cols:
            continue
        values = series[cols].to_numpy(dtype=float) * scale
        which = "car" if name in CARBODY else "wheel"
        names = (
            [name.replace("_", " ")]
            if cols == [name]
            else [f"{which} {c.rsplit('_', 1)[1]}" for c in cols]
        )
        names = [f"{label}, {n}" if label else n for n in names]
        colours = [WHEEL_COLOURS[k % len(WHEEL_COLOURS)] for k in range(len(cols))]
        _scalars(rec, f"records/{r}/{name}", indexes, values, names, colours)


def _strips(rec, path: str, indexes, x, y, counts) -> None:
    """Line strips ``(x[k], y[k])`` logged ``counts[i]`` at a time on ``indexes``."""
    strips = [np.stack([xk, yk], axis=-1) for xk, yk in zip(x, y)]
    rec.send_columns(
        path, indexes=indexes, columns=rr.LineStrips2D.columns(strips=strips).partition(counts)
    )


def _points(rec, path: str, indexes, x, y, labels) -> None:
    """One point per column of ``x, y`` (``[n_frames, n]``) on ``indexes``, labelled."""
    pos = np.stack([x, y], axis=-1).reshape(-1, 2)
    rec.send_columns(
        path,
        indexes=indexes,
        columns=rr.Points2D.columns(positions=pos).partition(np.full(len(x), x.shape[1])),
    )
    colours = [WHEEL_COLOURS[k % len(WHEEL_COLOURS)] for k in range(len(labels))]
    rec.log(path, rr.Points2D.from_fields(radii=[0.4], labels=labels, colors=colours), static=True)


def _log_track(rec, r: int, frames: pd.DataFrame, series: pd.DataFrame, scene) -> None:
    """The moving-element view of realisation ``r``: ``layers/`` (rail, slab and base,
    the pads between rail and slab, the wheels on the rail) and ``irregularity/`` (the
    irregularity under the train, the wheels on it); see :data:`TRACK_SCALE`."""
    info, pads, _ = scene
    times = np.unique(frames["t"].to_numpy())
    n_f = len(times)
    nodes = frames["r"].to_numpy()[: len(frames) // n_f]
    indexes = _time_columns(times, info["speed"] * times - info["lead_in"])
    one = np.ones(n_f, dtype=int)
    root = f"track/{r}"
    layer = {name: frames[name].to_numpy().reshape(n_f, -1) for name in LAYERS}
    for order, (name, u) in enumerate(reversed(layer.items())):
        _strips(rec, f"{root}/layers/{name}", indexes, [nodes] * n_f, -TRACK_SCALE * u, one)
        rec.log(
            f"{root}/layers/{name}",
            rr.LineStrips2D.from_fields(
                colors=[LAYER_COLOURS[name]],
                radii=[0.15 - 0.03 * order],
                labels=[name],
                show_labels=False,
                draw_order=[10.0 + order],
            ),
            static=True,
        )
    at = np.searchsorted(series["t"].to_numpy(), times)
    wheels = np.asarray(info["wheel_positions"], dtype=float)
    labels = [str(j + 1) for j in range(len(wheels))]
    rail = series[_series_columns(series, "rail_under_wheel")].to_numpy()[at]
    x_wheels = np.broadcast_to(wheels, rail.shape)
    _points(rec, f"{root}/layers/wheels", indexes, x_wheels, -TRACK_SCALE * rail, labels)
    if len(pads):
        groups = [pads.loc[pads["t"] == t, "r"].to_numpy() for t in times]
        x, y = [], []
        for k, g in enumerate(groups):
            top = np.interp(g, nodes, layer["rail"][k])
            bottom = np.interp(g, nodes, layer["slab"][k])
            x += [np.array([ri, ri]) for ri in g]
            y += [-TRACK_SCALE * np.array([a, b]) for a, b in zip(top, bottom)]
        _strips(rec, f"{root}/layers/pads", indexes, x, y, [len(g) for g in groups])
        rec.log(
            f"{root}/layers/pads",
            rr.LineStrips2D.from_fields(radii=[0.04], colors=[(60, 60, 60)]),
            static=True,
        )
    if "irregularity" in frames.columns:
        z = frames["irregularity"].to_numpy().reshape(n_f, -1)
        ok = np.isfinite(z)
        _strips(
            rec,
            f"{root}/irregularity/z",
            indexes,
            [nodes[k] for k in ok],
            [-IRREGULARITY_SCALE * zk[k] for zk, k in zip(z, ok)],
            one,
        )
        rec.log(
            f"{root}/irregularity/z",
            rr.LineStrips2D.from_fields(colors=[(110, 110, 110)], radii=[0.08]),
            static=True,
        )
        z_wheels = series[_series_columns(series, "irregularity")].to_numpy()[at]
        _points(
            rec,
            f"{root}/irregularity/wheels",
            indexes,
            x_wheels,
            -IRREGULARITY_SCALE * z_wheels,
            labels,
        )


def _log_irregularity(rec, r: int, samples: pd.DataFrame, scene) -> None:
    """The profile along the ground and its Welch PSD against the configured spectrum."""
    from scipy.signal import welch

    x, z = samples["x"].to_numpy(), samples["z"].to_numpy()
    root = f"irregularity/{r}"
    strip = np.stack([x, -IRREGULARITY_SCALE * z], axis=-1)
    rec.log(
        f"{root}/profile",
        rr.LineStrips2D([strip], colors=[(120, 120, 120)], radii=[0.08]),
        static=True,
    )
    dx = float(x[1] - x[0])
    f, psd = welch(z, fs=1.0 / dx, nperseg=min(len(z), 256))
    spectrum = scene[2] if scene is not None else pd.DataFrame(columns=["f", "S"])
    name = scene[0].get("spectrum", "configured") if scene is not None else "configured"
    rec.log(
        f"{root}/psd",
        rr.EncodedImage(contents=_psd_png(f, psd, spectrum, name, r), media_type="image/png"),
        static=True,
    )


def _psd_png(f, psd, spectrum: pd.DataFrame, name: str, r: int) -> bytes:
    """A log-log figure of the Welch PSD and the spectrum, as PNG bytes."""
    from matplotlib.figure import Figure  # no pyplot: no global state, no backend

    fig = Figure(figsize=(5.2, 3.6), layout="constrained")
    ax = fig.add_subplot()
    keep = f > 0
    ax.loglog(f[keep], psd[keep], color="0.4", lw=1, label=f"realisation {r} (Welch)")
    if len(spectrum):
        ax.loglog(spectrum["f"], spectrum["S"], color="C3", lw=1.6, label=f"{name} spectrum")
        ax.set_xlim(spectrum["f"].min() / 1.5, spectrum["f"].max() * 1.5)
        lo = spectrum["S"].min() / 10
        ax.set_ylim(lo, max(spectrum["S"].max(), psd.max()) * 3)
    ax.set_xlabel("spatial frequency f (1/m)")
    ax.set_ylabel("one-sided PSD S(f) (m$^2$ m)")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize="small")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def _log_distributions(rec, rows: pd.DataFrame, metrics: list[str], confidence: float) -> None:
    index = _sequence("realisation", rows["realisation"].to_numpy())
    for m in metrics:
        scale = HEADLINE[m][0]
        x = rows[m].to_numpy(dtype=float) * scale
        rec.log(f"distributions/{m}", _histogram(x), static=True)
        _scalars(rec, f"metrics/{m}", index, x)
        if len(x) >= 2:
            k, mean, half = stats.running_interval(x, confidence)
            values = np.stack([mean, mean - half, mean + half], axis=1)
            names = ["mean", f"{100 * confidence:g} % low", f"{100 * confidence:g} % high"]
            _scalars(
                rec,
                f"running/{m}",
                _sequence("realisation", k),
                values,
                names,
                [(31, 119, 180), (150, 150, 150), (150, 150, 150)],
            )


def study_blueprint(
    recorded, frames, samples, metrics, scene, title=None, extra=()
) -> rrb.Blueprint:
    """Opens on the moving track and the summary (and the ``extra`` views); the time
    series and the irregularity; the distributions (one view per quantity; the first
    recorded realisation's track, named ``title``)."""
    r0 = recorded[0] if recorded else None
    title = title or f"realisation {r0}"
    top = []
    if r0 is not None and r0 in frames and len(frames[r0]) and scene is not None:
        f = frames[r0]
        r_range = [float(f["r"].min()), float(f["r"].max())]
        deepest = TRACK_SCALE * max(-float(f["rail"].min()), 1e-5)
        rulers = rrb.Rulers(True, name_x="r (m)", name_y="down (0.1 mm)")
        bounds = rrb.VisualBounds2D(x_range=r_range, y_range=[-0.3 * deepest, 1.2 * deepest])
        wheels = len(scene[0]["wheel_positions"])
        name = (
            f"moving track, {title}: rail, slab, base deflection (0.1 mm, down) "
            f"along r (m), pads, wheels 1-{wheels} rear to front (moving right)"
        )
        views = [
            rrb.Spatial2DView(
                origin=f"track/{r0}/layers", rulers=rulers, name=name, visual_bounds=bounds
            )
        ]
        if "irregularity" in f.columns:
            z = IRREGULARITY_SCALE * max(float(np.nanmax(np.abs(f["irregularity"]))), 1e-5)
            rulers = rrb.Rulers(True, name_x="r (m)", name_y="up (mm)")
            bounds = rrb.VisualBounds2D(x_range=r_range, y_range=[-1.2 * z, 1.2 * z])
            views.append(
                rrb.Spatial2DView(
                    origin=f"track/{r0}/irregularity",
                    rulers=rulers,
                    name="irregularity under the train (mm, up) along r (m)",
                    visual_bounds=bounds,
                )
            )
        top.append(rrb.Vertical(*views, row_shares=[3, 2][: len(views)]))
    top.append(rrb.TextDocumentView(origin="summary", name="summary"))
    top += list(extra)
    series = []
    for name, (_, unit) in SERIES_UNITS.items():
        paths = [f"records/{r}/{name}" for r in recorded]
        if paths:
            label = f"{name.replace('_', ' ')} ({unit})"
            series.append(rrb.TimeSeriesView(origin="records", contents=paths, name=label))
    middle = [rrb.Tabs(*series, name="time series")] if series else []
    if r0 is not None and r0 in samples:
        rulers = rrb.Rulers(True, name_x="x (m)", name_y="z, up (mm)")
        middle.append(
            rrb.Tabs(
                rrb.Spatial2DView(origin=f"irregularity/{r0}/psd", name="irregularity PSD"),
                rrb.Spatial2DView(
                    origin=f"irregularity/{r0}/profile",
                    rulers=rulers,
                    name=f"irregularity of {title} along x",
                ),
                name="irregularity",
            )
        )
    rows = [rrb.Horizontal(*top, column_shares=[3, 1, 2][: len(top)])]
    if middle:
        rows.append(rrb.Horizontal(*middle, column_shares=[3, 2][: len(middle)]))
    if metrics:
        legend = rrb.PlotLegend(visible=False)
        hist = [
            rrb.BarChartView(
                origin=f"distributions/{m}", name=f"{_label(m)}: histogram", plot_legend=legend
            )
            for m in metrics
        ]
        running = [
            rrb.TimeSeriesView(
                origin=f"running/{m}", name=f"{_label(m)}: running mean (timeline realisation)"
            )
            for m in metrics
        ]
        rows.append(
            rrb.Tabs(
                rrb.Grid(*hist, grid_columns=4, name="distributions"),
                rrb.Grid(*running, grid_columns=4, name="running means"),
                name="distributions",
            )
        )
    return rrb.Blueprint(
        rrb.Vertical(*rows, row_shares=[5, 3, 3][: len(rows)]),
        rrb.TimePanel(timeline="time", state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )


# -- the records of any study ----------------------------------------------------------
def log_records(rec, records, frames, samples, scene, labels=None) -> None:
    """The time series, moving track and irregularity of every record of a store; the
    series named after ``labels[r]`` where given."""
    for r, series in sorted(records.items()):
        distance = None if scene is None else scene[0]["speed"] * series["t"] - scene[0]["lead_in"]
        _log_series(rec, r, series, distance, (labels or {}).get(r, ""))
        if scene is not None and r in frames and len(frames[r]):
            _log_track(rec, r, frames[r], series, scene)
        if r in samples:
            _log_irregularity(rec, r, samples[r], scene)


# -- a sweep ------------------------------------------------------------------------------
def _entity(label: str) -> str:
    """An entity path part for a curve's label (``percentile=25`` -> ``percentile_25``)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label)


def _setting(key: str, value) -> str:
    """``percentile=25`` for the key ``irregularity.percentile`` at 25.0."""
    shown = f"{value:g}" if isinstance(value, int | float) else str(value)
    return f"{key.rsplit('.', 1)[-1]}={shown}"


def sweep_axis(values) -> tuple[str | None, np.ndarray]:
    """``(suffix, integers)``: the swept values as a sequence timeline takes them:
    unchanged if they are integers, else times the least power of ten (up to 1e6) that
    makes them integers, named by ``suffix`` (e.g. ``" x10"``); None for other values."""
    try:
        x = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        return None, np.zeros(0, dtype=np.int64)
    for k in range(7):
        scaled = x * 10**k
        if np.allclose(scaled, np.rint(scaled), rtol=0, atol=1e-9 * max(1.0, np.abs(scaled).max())):
            return ("" if k == 0 else f" x{10**k:g}"), np.rint(scaled).astype(np.int64)
    return None, np.zeros(0, dtype=np.int64)


def write_sweep_recording(
    sweep_dir,
    table: pd.DataFrame,
    params: list[str],
    axis: list[str],
    rows: dict,
    confidence: float = 0.95,
) -> Path:
    """``sweep.rrd``: each headline metric's mean and interval against the first key of
    ``axis`` (the varying grid keys), one curve per value of the others, the histograms
    of ``rows`` (job name -> its realisation rows) at each grid point and the table."""
    names = [m for m in HEADLINE if f"{m}/mean" in table.columns]
    level = f"{100 * confidence:g} %"
    key = axis[0] if axis else None
    suffix, x = sweep_axis(table[key]) if key else (None, np.zeros(0))
    timeline = f"{key}{suffix}" if suffix is not None else "grid_point"
    if suffix is None:
        x = np.arange(len(table), dtype=np.int64)
    others = axis[1:]
    curves = [
        ", ".join(_setting(k, v) for k, v in zip(others, vals)) or "all"
        for vals in table[others].itertuples(index=False)
    ]

    def log(rec):
        for k, curve in enumerate(dict.fromkeys(curves)):
            pick = np.array([c == curve for c in curves])
            order = np.argsort(x[pick], kind="stable")
            index = _sequence(timeline, x[pick][order])
            colour = WHEEL_COLOURS[k % len(WHEEL_COLOURS)]
            label = "" if curve == "all" else f"{curve}: "
            for m in names:
                scale = HEADLINE[m][0]
                stat = [
                    table[f"{m}/{s}"].to_numpy(dtype=float)[pick][order] * scale
                    for s in ("mean", "ci_low", "ci_high")
                ]
                path = f"sweep/{m}/{_entity(curve)}"
                series = [f"{label}mean", f"{label}{level} low", f"{label}{level} high"]
                _scalars(rec, path, index, np.stack(stat, axis=1), series, [colour] * 3)
                rec.log(path, rr.SeriesLines.from_fields(widths=[2.5, 0.8, 0.8]), static=True)
                points = rr.SeriesPoints(colors=[colour] * 3, marker_sizes=[4, 2, 2], names=series)
                rec.log(path, points, static=True)
        for m in names:
            for job, xi, curve in zip(table["job"], x, curves):
                frame = rows.get(str(job))
                if frame is None or m not in frame.columns:
                    continue
                rec.set_time(timeline, sequence=int(xi))
                values = frame[m].to_numpy(dtype=float) * HEADLINE[m][0]
                rec.log(f"histograms/{m}/{_entity(curve)}", _histogram(values))
        shown = table[["job", *params, "n"]] if "n" in table.columns else table[["job", *params]]
        text = "# tmem sweep\n\n" + markdown_table(shown)
        if key is not None:
            text += (
                f"\n\nCurves: mean and {level} interval against `{key}` (timeline "
                f"`{timeline}`); scrub it to see each point's histograms."
            )
        rec.log("grid", text_document(text), static=True)

    span = max(int(x.max() - x.min()), 1) if len(x) else 1
    lo, hi = (int(x.min()) - span // 20, int(x.max()) + span // 20) if len(x) else (0, 1)
    axis_x = rrb.TimeAxis(
        view_range=rrb.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seq=lo), end=rrb.TimeRangeBoundary.absolute(seq=hi)
        )
    )
    whole = rrb.VisibleTimeRange(
        timeline, start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite()
    )
    legend = rrb.PlotLegend(visible=False)
    curve_legend = rrb.PlotLegend(corner="RightTop") if len(set(curves)) > 1 else legend
    curves_views = [
        rrb.TimeSeriesView(
            origin=f"sweep/{m}",
            name=f"{_label(m)}: mean (thick), {level} interval, against {timeline}",
            axis_x=axis_x,
            time_ranges=whole,
            plot_legend=curve_legend,
        )
        for m in names
    ]
    hist = [
        rrb.BarChartView(
            origin=f"histograms/{m}",
            plot_legend=legend,
            name=f"{_label(m)}: histogram at the selected point",
        )
        for m in names
    ]
    blueprint = rrb.Blueprint(
        rrb.Horizontal(
            rrb.Grid(*curves_views, grid_columns=4, name="curves"),
            rrb.Tabs(
                rrb.TextDocumentView(origin="grid", name="grid points"),
                rrb.Grid(*hist, grid_columns=2, name="histograms"),
                name="table",
            ),
            column_shares=[3, 1],
        ),
        rrb.TimePanel(timeline=timeline, state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )
    return save_recording(Path(sweep_dir) / "sweep.rrd", log, blueprint)
