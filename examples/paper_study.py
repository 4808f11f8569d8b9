"""The paper's whole study from Python, in a few lines (headless; report in ./study_example/).

python examples/paper_study.py [--out DIR] [--samples N]
"""

from __future__ import annotations

import argparse

import macpherson as mp
from macpherson.analysis.study import StudyOptions, run_study
from macpherson.output.report import write_report


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="study_example")
    ap.add_argument("--samples", type=int, default=1000, help="Monte Carlo samples per check")
    args = ap.parse_args()
    result = run_study(
        mp.bundled("macpherson.urdf"),
        mp.bundled("macpherson.tolerances.toml"),
        options=StudyOptions(mc_samples=args.samples, whole_samples=100),
    )
    write_report(result, args.out)
    for name, tr in result.initial.items():
        opt = result.optima["min_cost"].mvfo[name]
        print(
            f"{name:>7}: minimum reliability {tr.min_value:.4f} at {tr.min_travel * 1e3:+.0f} mm"
            f" -> {opt.min_value:.4f} after minimum-cost allocation"
        )
    a = result.optima["min_cost"].allocation
    print(f"cost {a.cost_initial:.2f} -> {a.cost_optimal:.2f}; report: {args.out}/report.html")


if __name__ == "__main__":
    main()
