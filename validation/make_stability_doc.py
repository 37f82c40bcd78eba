"""Writes docs/stability.md (and its figures in docs/stability/) from the stability study's own tables and
from the extreme-configuration cases; nothing is typed by hand.

    validation/.venv/bin/python validation/make_stability_doc.py

The study is case 7 (`validation/cases/case7_stability.py`: `drape stability` on
`validation/scenes/stability_membrane.toml` and `stability_springs.toml`). The section "Extreme
configurations" calls `cases.extreme.run_all(drape, workdir)` when that module exists (each case a dict with
`name`, `scene`, `what`, `requirement`, `outcome`, `passed`) and says so when it does not. The page is
written atomically at the end; a failure leaves the previous one in place.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import sys
import tempfile
import time
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import drapeval  # noqa: E402
from cases import case7_stability as case7  # noqa: E402

DOC = drapeval.REPO / "docs" / "stability.md"
FIGDIR = drapeval.REPO / "docs" / "stability"
MAX_FIGURE_BYTES = 200_000


def fmt(v, spec="{:.3g}"):
    return "-" if v is None else spec.format(v)


def scene_facts(s: dict) -> dict:
    """Grid cells, drag and gravity of a study's scene, read from its echo."""
    t = tomllib.loads(s["scene_echo"])
    cells = t["mesh"]["grid"]["cells"]
    load = t.get("load", {})
    return {
        "grid": f"{cells[0]}x{cells[1]}",
        "drag": load.get("drag", 0.0),
        "gravity": "no gravity" if not any(load.get("gravity", [0.0])) else f"gravity {load['gravity']}",
        "energy": t["energy"],
    }


def jury_ratio(row: dict) -> float:
    """Symplectic Euler with drag is stable for h^2 omega^2 + 2 h gamma < 4 (Jury), i.e. below
    2/omega (sqrt(1 + (gamma/omega)^2) - gamma/omega); this is that factor, gamma from the drag estimate
    gamma/omega^2."""
    omega = 2.0 / row["estimate"]
    gamma = (row["drag_estimate"] or 0.0) * omega**2
    q = gamma / omega
    return (1 + q * q) ** 0.5 - q


def spread(s: dict) -> float:
    """max - min of symplectic Euler's measured / estimate over the stiffnesses of a study."""
    r = [row["ratio"] for row in case7.critical_rows(s) if row["integrator"] == "symplectic-euler"]
    return max(r) - min(r)


def claims(studies: dict) -> str:
    """The three claims, each with the measured figure that decides it."""
    lines = []
    se = [
        (name, r)
        for name, s in studies.items()
        for r in case7.critical_rows(s)
        if r["integrator"] in ("symplectic-euler", "baseline")
    ]
    worst = max(se, key=lambda nr: abs(nr[1]["ratio"] - 1.0) if nr[1]["ratio"] else float("inf"))
    ok1 = all(r["ratio"] is not None and abs(r["ratio"] - 1) <= case7.TOLERANCE for _, r in se)
    ratios = [r["ratio"] for _, r in se if r["ratio"] is not None]
    lines.append(
        f"1. **Explicit critical time step = 2/omega_max within {case7.TOLERANCE:.0%}**: "
        f"{'holds' if ok1 else 'FAILS'} for symplectic Euler and the baseline at all {len(se)} "
        f"(study, integrator, stiffness) points; measured / estimate from {min(ratios):.4f} to {max(ratios):.4f} "
        f"(worst: {worst[1]['integrator']} in the {worst[0]} study at {worst[1]['stiffness']:.0e}). "
        "Slopes of log dt_crit against log stiffness: "
        + ", ".join(
            f"{name} {k} {case7.slope(s, k):.4f}"
            for name, s in studies.items()
            for k in ("symplectic-euler", "baseline")
            if k in s["parameters"]["integrators"]
        )
        + " (-1/2 expected)."
    )
    def implicit(name, integrators):
        return [c for c in studies[name]["cells"] if c["integrator"] in integrators]

    descent = [c for name in studies for c in implicit(name, ("backward-euler", "bdf2"))]
    bw_clamp = [c for name in ("membrane", "springs") for c in implicit(name, ("baraff-witkin",))]
    bw_raw = implicit("springs-raw", ("baraff-witkin",))
    failed = [c for s in studies.values() for c in s["cells"] if c["status"] == "failed"]

    def n_unstable(cs):
        return sum(c["status"] == "unstable" for c in cs)

    raw_bad = [c for c in bw_raw if c["status"] == "unstable"]
    where = "; ".join(f"k = {c['stiffness']:.0e}, dt = {c['dt']:.0e} (strain {c['max_strain']:.2f} by step {c['steps']})" for c in raw_bad)
    lines.append(
        f"2. **Implicit integrators never blow up**: backward Euler and BDF2: {n_unstable(descent)} of "
        f"{len(descent)} cells unstable (all three studies). Baraff-Witkin with its default, clamped Hessian: "
        f"{n_unstable(bw_clamp)} of {len(bw_clamp)} (membrane and springs). **Baraff-Witkin on the raw Hessian: "
        f"{len(raw_bad)} of {len(bw_raw)} cells unstable**{(' (springs: ' + where + ')') if raw_bad else ''}: one "
        "linear solve with an indefinite matrix (compressed springs have negative transverse stiffness) has no "
        "descent guarantee, which is why drape's Baraff-Witkin clamps the Hessian per element unless a scene "
        "says `projection = \"none\"`. "
        f"{len(failed)} cells failed in all, each with its residual or solver message in stability.json (table below)."
    )
    be = [c for c in case7.cells(studies["membrane"], "backward-euler") if c["status"] == "stable"]
    gain = max(c["max_step_gain_rel"] for c in be)
    lines.append(
        f"3. **Backward Euler never gains energy without external work** (membrane: no gravity, drag or wind): "
        f"the largest per-step energy change over its {len(be)} stable cells is {gain:.2e} of the energy scale "
        f"(bound {case7.ENERGY_GAIN:.0e}, Newton's force-balance tolerance): "
        f"{'holds' if gain <= case7.ENERGY_GAIN else 'FAILS'}."
    )
    return "\n".join(lines)


def unusual(studies: dict) -> str:
    rows = []
    for name, s in studies.items():
        for c in case7.unusual_cells(s):
            rows.append(
                [
                    name,
                    c["integrator"],
                    c["stiffness"],
                    c["dt"],
                    c["status"],
                    c["max_step_gain_rel"],
                    c["energy_drift"],
                    c["max_residual"],
                    c["reason"][:120] or "-",
                ]
            )
    if not rows:
        return "No failed cell, and no implicit cell gained more than the bound in any step."
    return (
        "Cells that failed, and implicit cells whose energy rose in some step by more than "
        f"{case7.ENERGY_GAIN:.0e} of the scale (allowed for Baraff-Witkin and BDF2, which are not energy-"
        "diminishing step by step; never for backward Euler):\n\n"
        + drapeval.markdown_table(
            ["study", "integrator", "stiffness", "dt (s)", "status", "max step gain / scale", "drift", "max residual", "reason"],
            rows,
            fmt={2: "{:.0e}", 3: "{:.0e}", 5: "{:.2e}", 6: "{:.3f}", 7: "{:.2e}"},
        )
    )


def extreme_section() -> str:
    head = "## Extreme configurations\n\n"
    if importlib.util.find_spec("cases.extreme") is None:
        return head + (
            "`validation/cases/extreme.py` does not exist yet, so this section is empty; regenerate this page "
            "with `validation/make_stability_doc.py` once it does.\n"
        )
    extreme = importlib.import_module("cases.extreme")
    with tempfile.TemporaryDirectory(prefix="drape_extreme_") as work:
        results = extreme.run_all(drapeval.drape_binary(), Path(work))
    rows = [
        [r["name"], f"`{r['scene']}`", r["what"], r["requirement"], r["outcome"], "yes" if r["passed"] else "**no**"]
        for r in results
    ]
    passed = sum(bool(r["passed"]) for r in results)
    return head + (
        f"Each case is a scene in `docs/scenes/extreme/` run by `validation/cases/extreme.py`; {passed} of "
        f"{len(results)} meet their requirement.\n\n"
        + drapeval.markdown_table(["case", "scene", "what it does", "requirement", "outcome (measured)", "passed"], rows)
        + "\n"
    )


def main() -> int:
    FIGDIR.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    studies = {name: case7.study(name) for name in case7.STUDIES}
    print(f"studies: {time.perf_counter() - t:.1f} s", file=sys.stderr)
    import matplotlib.pyplot as plt

    for name in studies:
        plt.close(case7.plot_map(studies[name], FIGDIR / f"map_{name}.png", title=f"{name}: stability map"))
        shutil.copyfile(case7.CACHE / name / "stability.svg", FIGDIR / f"map_{name}.svg")
    bisected = {n: s for n, s in studies.items() if s["parameters"]["bisect"]}
    plt.close(case7.plot_critical(bisected, FIGDIR / "critical.png"))
    for fig in FIGDIR.glob("*"):
        if fig.stat().st_size > MAX_FIGURE_BYTES:
            print(f"make_stability_doc: {fig} is {fig.stat().st_size} bytes (> {MAX_FIGURE_BYTES})", file=sys.stderr)
            return 1
    m, sp = studies["membrane"], studies["springs"]
    p = m["parameters"]
    sc = studies["springs-raw"]
    fm, fs = scene_facts(m), scene_facts(sp)
    springs = {k: fs["energy"][0][k]["stiffness"] for k in ("structural", "shear", "bend")}
    softest = min((r for r in case7.critical_rows(sp) if r["integrator"] == "symplectic-euler"), key=lambda r: r["stiffness"])
    scene_m, scene_s, scene_c = (f"validation/scenes/{case7.STUDIES[n][0]}" for n in ("membrane", "springs", "springs-raw"))
    parts = [
        f"""# Stability: stiff and extreme cases

Generated by `validation/make_stability_doc.py` from `drape stability` (case 7,
`validation/cases/case7_stability.py`) and the extreme-configuration cases; do not edit by hand. drape
{m['drape_version']}, the binary built with cargo profile `{drapeval.cargo_profile()}` (`DRAPE_PROFILE`); wall
times are that build's on a shared 2-core machine, for comparing cells with each other.

## From Rust: the drape-study library

The study is the library crate `drape-study` (`drape::study` in the facade): a `StabilitySpec` (the
sweep, `Sweep::Young` or `Sweep::SpringK`, time steps, integrators, steps, perturbation, bisect; `Default`
is the study `drape stability SCENE` runs) goes in, a `StabilityStudy` (what stability.json holds: every
cell and critical row, `serde` `Serialize`) comes out. The binary only writes the files and draws
stability.svg. From Python the same study is `drape.stability(scene, young=..., dt=..., integrators=...,
steps=..., bisect=...)`, with `.cells` and `.critical` as numpy tables (docs/python.md, "Studies").

```rust,no_run
use drape::study::{{SceneSource, stability::{{self, Scheme, StabilitySpec, Sweep}}}};

let scene = SceneSource::from_file("docs/scenes/default.toml")?;
let spec = StabilitySpec {{
    sweep: Some(Sweep::Young(vec![1e4, 1e6])),
    dt: Some(vec![1e-4, 1e-3, 1e-2]),
    integrators: Some(vec![Scheme::SymplecticEuler, Scheme::BackwardEuler]),
    bisect: true,
    ..StabilitySpec::default()
}};
let study = stability::run(&spec, &scene, &())?;
for c in &study.critical {{
    println!("{{}} at {{:e}}: measured {{:?}}, 2/omega_max {{:e}}", c.integrator.name(), c.stiffness,
        c.measured_stable, c.symplectic_estimate);
}}
# Ok::<(), drape::study::StudyError>(())
```

(The doctest of `drape_study::stability`; `crates/study/tests/docs.rs` keeps the two equal.)

## The study

`drape stability SCENE` (docs/cli.md) sweeps a stiffness against the time step for every integrator. Each
cell runs the scene for {p['steps']} steps from its initial state plus a seeded perturbation of the free
vertices ({p['perturbation']:g} of the mean rest edge length, uniform in a cube, seed {p['seed']:#x}), so the
fastest mode starts with energy. A cell is

* **unstable** if a step fails with `IntegrateError::Unstable` or a non-finite value, or the total energy
  H = kinetic + elastic + gravity potential rises above its initial value by more than {p['growth_limit']:g}
  times the energy scale max(K_0 + E_0, sum m |g| L) (drape-integrate's explicit detector, applied to every
  integrator and to the baseline);
* **failed** if any Newton step did not converge (the count and the max residual are recorded) or the solver
  returned an error (its message);
* **stable** otherwise.

Per cell: status, energy drift (H_last - H_0) / scale, the largest per-step change max(H_n+1 - H_n), the
largest edge strain |l/L - 1| (every step), Newton iterations (mean, max), the largest residual and the wall
time. With `--bisect` each explicit integrator's largest stable dt is bracketed by bisection on log(dt) to
{p['bisect_tolerance']:.1%} (starting off the estimate, at 0.6 of it), at every stiffness, and compared with
`critical_time_step` = 2/omega_max, omega_max^2 the top eigenvalue of M^-1 K at the rest state (power
iteration).

Three scenes, {len(p['stiffness'])} stiffnesses ({min(p['stiffness']):.0e} .. {max(p['stiffness']):.0e}, one per
decade, density fixed) x {len(p['dt'])} time steps ({min(p['dt']):.0e} .. {max(p['dt']):.0e} s):

* `{scene_m}`: {fm['grid']} StVK + hinge cloth pinned at two corners, {fm['gravity']}, drag {fm['drag']:g}, no
  wind; Young's modulus swept on both terms; the five integrators.
* `{scene_s}`: {fs['grid']} springs-only cloth (structural, shear = {springs['shear'] / springs['structural']:g},
  bend = {springs['bend'] / springs['structural']:g} of structural), drag {fs['drag']:g} N s/m per vertex,
  {fs['gravity']}; structural k swept (the ratios kept); the five integrators and the drape-springs
  baseline's own symplectic Euler.
* `{scene_c}`: the same springs cloth, implicit integrators only, on the raw elastic Hessian
  (`projection = "none"`). Backward Euler and BDF2 use the raw Hessian by default in every study (Newton
  with a line search and regularise-and-retry); Baraff-Witkin clamps it per element by default, and this
  study shows why.

## The issue's claims

{claims(studies)}

## Stability maps

Green stable, red unstable, orange failed; the dashed line is 2/omega_max, the dots the bisected critical
dt. (drape's own SVG maps: [membrane](stability/map_membrane.svg), [springs](stability/map_springs.svg),
[springs, raw Hessian](stability/map_springs-raw.svg).)

![membrane map](stability/map_membrane.png)

![springs map](stability/map_springs.png)

![springs map, raw Hessian](stability/map_springs-raw.png)

### Per integrator, membrane

{case7.summary_table(m)}

### Per integrator, springs

{case7.summary_table(sp)}

### Per integrator, springs on the raw Hessian

{case7.summary_table(sc)}

Drift and per-step gain are relative to each cell's energy scale (here the perturbation's energy, since
nothing else is in the scale without gravity); a drift of -1 means the integrator dissipated all of it.

{unusual(studies)}

## Explicit critical time step against the estimate

![critical dt](stability/critical.png)

### Membrane

{case7.critical_table(m)}

### Springs

{case7.critical_table(sp)}

**Symplectic Euler** (drape's and the baseline's, which step the same springs identically) is stable up
to 2/omega_max and unstable just above, at every stiffness: the estimate is the limit, not only a bound.
On the membrane the ratio is the same at every stiffness (spread {spread(m):.1e}), as it must be: with no
gravity and no drag the elastic force is proportional to E, so the discrete problem at (E, dt) is the
problem at (a E, dt / sqrt(a)) and the whole study is one study rescaled; drag breaks that scaling, and the
springs' ratios move at the soft end.
The measured value can sit a fraction of a percent above it: the power iteration's Rayleigh quotient
approaches omega_max^2 from below, and a mode that starts with little energy needs more steps than a cell
has to cross the bound when dt is barely above the limit. With drag it can sit below: the limit is then
h^2 omega^2 + 2 h gamma < 4 (Jury), 2/omega_max times {jury_ratio(softest):.4f} at the softest springs
(k = {softest['stiffness']:.0e}, measured ratio {softest['ratio']:.4f}, within the bisection's
{p['bisect_tolerance']:.1%}). The baseline's own Gershgorin bound
(`MassSpring::stable_step`) is sufficient but pessimistic.

**Forward Euler** has no 2/omega_max limit. Undamped, its amplification per step is
sqrt(1 + h^2 omega^2) > 1 at every dt; with drag a per vertex (gamma = a/m) the one-step matrix
[[1, h], [-h omega^2, 1 - h gamma]] has determinant 1 - h gamma + h^2 omega^2, so it is stable only for
h < gamma / omega^2 (the "FE drag" column). What the bisection measures is therefore a property of the
horizon: the dt at which the growth (1 - h gamma + h^2 omega^2)^N reaches the bound within N = {p['steps']}
steps, h_N (the "FE horizon" column; measured / h_N is the comparison that makes sense, and it is not a
stability limit: run longer and forward Euler fails at any dt). With this scene's small drag,
gamma / omega^2 is orders of magnitude below h_N: the drag-stable regime is not reachable in {p['steps']} steps.

{extreme_section()}
## Reproduce

```sh
cargo build --release -p drape-cli
target/release/drape stability {scene_m} --bisect --out /tmp/membrane-stability
target/release/drape stability {scene_s} --bisect --out /tmp/springs-stability
validation/.venv/bin/python -m pytest -q validation/tests/test_case7_stability.py   # the claims
validation/.venv/bin/python validation/make_stability_doc.py                        # this page
```

The notebook `validation/notebooks/07_stability.py` draws the same figures.
"""
    ]
    tmp = DOC.with_suffix(".md.tmp")
    tmp.write_text("\n".join(parts))
    os.replace(tmp, DOC)
    print(f"wrote {DOC}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
