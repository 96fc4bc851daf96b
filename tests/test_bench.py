"""The benchmark cannot rot: a smoke run of `tracked-fmus bench --quick`
(one short run of each measurement) must finish and report the time each
FMU spends in its C calls inside the three-FMU loop. Figures, not
assertions: only that they are there and finite."""

import re
import subprocess
import sys


def test_the_quick_bench_runs_and_reports_each_fmus_time_inside_the_loop(fmus):
    out = subprocess.run([sys.executable, "-m", "tracked_fmus", "bench", "--quick", "--fmus", str(fmus)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    loop = out.stdout.split("D_estimated_paper_exact", 1)[1].split("B_engineered_real_plant", 1)[0]
    per_fmu = re.search(r"in C calls [\d.]+ us/step \(([^)]*)\)", loop)
    assert per_fmu, out.stdout
    times = dict(re.findall(r"(\w+) ([\d.]+)", per_fmu.group(1)))
    assert set(times) == {"plant", "estimator", "controller"}, per_fmu.group(1)
    assert all(float(t) > 0.0 for t in times.values())
    assert re.search(r"System\(master='jacobi'\): wall \d+ ms", loop)
