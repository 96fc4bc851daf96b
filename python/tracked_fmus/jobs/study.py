"""The many-seed studies behind the published tables: each runs one dask
campaign per cell (or, for the estimation study, loops in this process) and
writes a Markdown table; together they make docs/results.md.

- `robustness`: a plant that differs from the controller's model (mu_t, c,
  phi, m), perfect feedback and the estimator in the loop;
- `terrain`: ground the estimator and the controller were not told about,
  the paper's turn, the tramming circle and the waypoint path, and a
  campaign that draws the ground and the load;
- `estimation`: the estimate's errors against the sensors' noise levels;
- `estimation_study`: the estimator in the loop over many seeds, both
  masters, and the heading alignment from an unknown start;
- `glitch`: one step of absurd feedback, how far the vehicle is from the
  undisturbed run half a second later, both masters, the estimated loop over
  many seeds;
- `design`: the controller's and the estimator's design choices against
  their alternatives (`course_speed`, the slip-angle weight, `use_encoders`);
- `mismatch`: what `health` reads when the estimator is not told a parameter
  of the plant's (the README's wiring section);
- `host_step`: the tracking at communication steps from 1 ms to 100 ms.

The campaigns go below `--campaigns` (one folder per study), each study's
table into `<campaigns>/<study>.md`, and when every study has a table there,
all of them into `--out` (default docs/results.md).
"""

from __future__ import annotations

import pathlib
import time

from tracked_fmus import __version__
from tracked_fmus.jobs import (design_study, estimation_study, estimation_table, glitch_study, host_step_study,
                               mismatch_study, one_of, robustness, terrain_study)

#: study -> (title, default seeds per cell)
STUDIES = {
    "robustness": ("Robustness to a plant that differs from the controller's model", robustness.SEEDS),
    "terrain": ("Ground the loop was not told about", terrain_study.SEEDS),
    "estimation": ("Estimation errors against the sensors' noise", estimation_table.SEEDS),
    "estimation_study": ("The estimator in the loop over many seeds", 50),
    "glitch": ("One step of absurd feedback", glitch_study.SEEDS),
    "design": ("Design choices against their alternatives", design_study.SEEDS),
    "mismatch": ("What the estimator is not told", mismatch_study.SEEDS),
    "host_step": ("Communication steps other than 1 ms", host_step_study.SEEDS),
}


def run_study(name: str, fmus: pathlib.Path, campaigns: pathlib.Path, seeds: int, workers: int | None) -> str:
    """Runs one study; returns its Markdown table (without a title)."""
    folder = campaigns / name
    if name == "robustness":
        text, _ = robustness.write(fmus, None, folder, seeds, workers)
        return text
    if name == "terrain":
        text, _ = terrain_study.write(fmus, None, folder, seeds, workers)
        return text
    if name == "estimation":
        return estimation_table.table(estimation_table.study(fmus, folder, seeds, workers)) + "\n"
    if name == "estimation_study":
        return estimation_study.table(estimation_study.study(fmus, seeds)) + "\n"
    if name == "glitch":
        return glitch_study.table(glitch_study.study(fmus, seeds)) + "\n"
    if name == "design":
        return design_study.table(design_study.study(fmus, seeds)) + "\n"
    if name == "mismatch":
        return mismatch_study.table(mismatch_study.study(fmus, seeds)) + "\n"
    if name == "host_step":
        return host_step_study.table(host_step_study.study(fmus, seeds)) + "\n"
    raise KeyError(name)


def assemble(campaigns: pathlib.Path, out: pathlib.Path) -> bool:
    """Writes every study's table from `campaigns` into `out`; False (and
    nothing written) if a study has no table there yet."""
    parts = []
    for name, (title, _) in STUDIES.items():
        table = campaigns / f"{name}.md"
        if not table.is_file():
            return False
        text = table.read_text().strip()
        if text.startswith("# "):  # the study's own title: the section's heading says it
            text = text.split("\n", 1)[1].strip()
        # the study's own headings one level below its section's
        text = "\n".join("#" + line if line.startswith("#") else line for line in text.splitlines())
        parts.append(f"## {title}\n\n" + text + "\n")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(f"# Results of the many-seed studies\n\nWritten by `tracked-fmus study` (tracked_fmus "
                   f"{__version__}); each table names the study and the campaigns behind it. Rerun it after a "
                   "change to the FMUs and commit what changed.\n\n" + "\n".join(parts))
    return True


def add_arguments(p):
    p.add_argument("studies", nargs="*", type=one_of(list(STUDIES), "study"), metavar="STUDY",
                   help=f"which (default: all): {', '.join(STUDIES)}")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("docs/results.md"),
                   help="the tables of all studies (default docs/results.md), written once every study has one")
    p.add_argument("--campaigns", type=pathlib.Path, default=pathlib.Path("results/studies"),
                   help="folder of the studies' campaigns and tables (default results/studies)")
    p.add_argument("--seeds", type=int, help="runs per cell (default: each study's own, 20 or 50)")
    p.add_argument("--workers", type=int, help="local dask workers (default: one per core)")


def run(args) -> int:
    args.studies = args.studies or list(STUDIES)
    args.campaigns.mkdir(parents=True, exist_ok=True)
    for name in args.studies:
        start = time.perf_counter()
        text = run_study(name, args.fmus, args.campaigns, args.seeds or STUDIES[name][1], args.workers)
        (args.campaigns / f"{name}.md").write_text(text)
        print(text)
        print(f"  {name}: {time.perf_counter() - start:.0f} s -> {args.campaigns / name}.md")
    if assemble(args.campaigns, args.out):
        print(f"all studies -> {args.out}")
    else:
        print(f"{args.out} not written: not every study has a table in {args.campaigns} yet")
    return 0
