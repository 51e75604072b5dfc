"""Thesis section 5.5: Wang's MEM model against the thesis's own, at 72 km/h on a smooth rail.

Wang's model: continuous pads, Euler-Bernoulli beams, a linear contact spring
``kc = 1.325e9 N/m``; the thesis's (tmem's default): discrete pads, Timoshenko beams, Hertz
contact. Both on CRTS II with CRH3 at 72 km/h, no irregularity, reference engine. Between
them, each of the three differences alone, so that each part of the gap is named. Writes
``results.csv`` (one row per model), ``profiles.csv`` (rail deflection along ``r`` at the
end), ``forces.csv`` (wheel 1's contact force in time), ``table.md`` and two figures.

    python experiments/validation_wang/run.py              # about 3 minutes on 2 cores
    python experiments/validation_wang/run.py --travel 2 --out /tmp/wang   # smoke test
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

import tmem  # noqa: E402
from tmem.scenario import Scenario  # noqa: E402
from tmem.study import reference_engine  # noqa: E402

HERE = Path(__file__).resolve().parent
WANG = ["track.pads=continuous", "track.beam=euler_bernoulli", "vehicle.contact.law=linear"]
THESIS = ["track.pads=discrete", "track.beam=timoshenko", "vehicle.contact.law=hertz"]
#: model -> overrides; from Wang's to the thesis's one difference at a time.
MODELS = {
    "Wang: continuous pads, Euler-Bernoulli, linear contact": WANG,
    "Wang with discrete pads": [THESIS[0], *WANG[1:]],
    "Wang with Timoshenko beams": [WANG[0], THESIS[1], WANG[2]],
    "Wang with Hertz contact": [*WANG[:2], THESIS[2]],
    "thesis: discrete pads, Timoshenko, Hertz": THESIS,
}


def simulate(overrides: list[str], lead_in: float, travel: float):
    cfg = tmem.load_config(
        [
            "speed_kmh=72",
            "irregularity=none",
            f"simulation.lead_in={lead_in}",
            f"simulation.travel={travel}",
            "simulation.ramp=0",
            *overrides,
        ]
    )
    scenario = Scenario.from_config(cfg)
    return scenario, reference_engine(scenario).run(None)


def main(lead_in: float, travel: float, out: Path) -> pd.DataFrame:
    out.mkdir(parents=True, exist_ok=True)
    rows, profiles, forces = [], {}, {}
    for name, overrides in MODELS.items():
        scenario, result = simulate(overrides, lead_in, travel)
        r, rail = result.profile("rail")
        f = result.contact_force[:, 0]
        p0 = result.static_contact_force[0]
        under = result.rail_under_wheel[:, 0]
        rows.append(
            {
                "model": name,
                "rail_max_mm": -1e3 * rail.min(),
                "rail_under_wheel_1_mean_mm": -1e3 * under.mean(),
                "force_1_static_kN": 1e-3 * p0,
                "force_1_mean_kN": 1e-3 * f.mean(),
                "force_1_range_kN": 1e-3 * (f.max() - f.min()),
                "slab_max_mm": 1e3 * result.metrics["slab_displacement_max"],
                "base_max_mm": 1e3 * result.metrics["base_displacement_max"],
            }
        )
        profiles[name] = pd.Series(rail, index=r)
        forces[name] = pd.Series(f, index=result.t)
        print(
            f"{name}: rail {rows[-1]['rail_max_mm']:.4f} mm, force range "
            f"{rows[-1]['force_1_range_kN']:.3f} kN",
            flush=True,
        )
    table = pd.DataFrame(rows)
    table.to_csv(out / "results.csv", index=False)
    pd.DataFrame(profiles).rename_axis("r").to_csv(out / "profiles.csv")
    pd.DataFrame(forces).rename_axis("t").to_csv(out / "forces.csv")
    cols = list(table.columns)
    lines = ["| " + " | ".join(cols) + " |", "|---|" + "---|" * (len(cols) - 1)]
    lines += [
        "| " + " | ".join([row[0], *(f"{v:.4f}" for v in row[1:])]) + " |"
        for row in table.itertuples(index=False)
    ]
    (out / "table.md").write_text("\n".join(lines) + "\n")
    figures(profiles, forces, scenario, out)
    return table


def figures(profiles: dict, forces: dict, scenario, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(9, 3.6), layout="constrained")
    for k, (name, s) in enumerate(profiles.items()):
        ax.plot(
            s.index,
            1e3 * s.to_numpy(),
            lw=1.2 if k in (0, len(profiles) - 1) else 0.7,
            ls="-" if k in (0, len(profiles) - 1) else "--",
            label=name,
        )
    for r in scenario.model.wheel_positions:
        ax.axvline(r, color="0.8", lw=0.6, zorder=0)
    ax.set_xlim(-20, 20)
    ax.set_xlabel("r (m), frame moving with the train; wheels at the grey lines")
    ax.set_ylabel("rail deflection (mm, up)")
    ax.legend(fontsize="small")
    fig.savefig(out / "rail_profile.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(9, 3.6), layout="constrained")
    for name, s in forces.items():
        ax.plot(s.index, 1e-3 * s.to_numpy(), lw=0.9, label=name)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("contact force, wheel 1 (kN)")
    ax.legend(fontsize="small")
    fig.savefig(out / "contact_force.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lead-in", type=float, default=20.0, help="m before recording")
    parser.add_argument("--travel", type=float, default=20.0, help="m recorded")
    parser.add_argument("--out", type=Path, default=HERE)
    args = parser.parse_args()
    main(args.lead_in, args.travel, args.out)
    print((args.out / "table.md").read_text())
