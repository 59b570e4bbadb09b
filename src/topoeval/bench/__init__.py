"""`topoeval bench`: scenes x mappers x conditions, simulated, mapped, evaluated and tabulated.

    from topoeval.bench import make_spec, run_bench, write_outputs
    spec = make_spec(quick=True)
    records = run_bench(spec, "results", jobs=2)
    rows = write_outputs(records, "results")
"""

from .aggregate import bootstrap_ci, summary
from .report import write_outputs
from .runner import run_bench
from .spec import CONDITIONS, BenchSpec, make_spec

__all__ = ["BenchSpec", "CONDITIONS", "bootstrap_ci", "make_spec", "run_bench", "summary", "write_outputs"]
