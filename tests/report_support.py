"""The report without its figures drawn, for the tests that never look at a figure.

Drawing and encoding a report's nine figures (matplotlib's constrained layout and Agg) is nine
tenths of the time a report takes (about 10 s of 11 here).  ``undrawn_save`` stands in for
``grounding.analysis.plots.save``, through which the report writes every figure: the figure is
still built from the data by the report's own code and saved under its own name, only not
rasterised (an empty file takes its place).  A test that asks which figures a report made
still sees it; the figures themselves, drawn and saved as the product does, are checked on
the one real report conftest's ``smoke_report`` renders (tests/test_analysis_report.py,
tests/test_contract_report.py).

In this process: conftest's ``undrawn_figures`` fixture.  In a `grounding` process of its own:
``run_cli(..., figures=False)`` (conftest), which runs ``UNDRAWN_MAIN``.
"""

from __future__ import annotations

from pathlib import Path

TESTS = Path(__file__).resolve().parent


def undrawn_save(fig, path: Path) -> Path:
    """``plots.save`` without the drawing: the figure closed, an empty file at ``path``."""
    from grounding.analysis import plots

    plots.plt.close(fig)
    Path(path).write_bytes(b"")
    return path


def undrawn_report(run, **kwargs) -> Path:
    """``write_report(run, workers=1, ...)`` in this process with its figures built but not
    drawn (``undrawn_save``); ``plots.save`` is the product's again when it returns."""
    import pytest

    from grounding.analysis import plots
    from grounding.analysis.report import write_report

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(plots, "save", undrawn_save)
        return write_report(run, workers=1, **kwargs)


def undraw() -> None:
    """Make every report this process writes from now on leave its figures undrawn."""
    from grounding.analysis import plots

    plots.save = undrawn_save


# `python -c UNDRAWN_MAIN ARGS...` is `python -m grounding.cli.main ARGS...` with undraw() first
UNDRAWN_MAIN = (f"import runpy, sys; sys.path.insert(0, {str(TESTS)!r}); "
                "import report_support; report_support.undraw(); del sys.path[0]; "
                "runpy.run_module('grounding.cli.main', run_name='__main__', alter_sys=True)")
