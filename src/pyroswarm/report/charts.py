"""matplotlib, headless, and its figures as inline SVG for the self-contained HTML reports."""

from __future__ import annotations

import io


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed), imported only when a report is drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # text stays text in the SVG (the browser's fonts): readers can search, copy and zoom it, and
    # tests can read what a chart's axes and legend say
    plt.rcParams["svg.fonttype"] = "none"

    return plt


def to_svg(fig) -> str:
    """The figure as an inline <svg> element (XML prolog and doctype dropped), and closed."""
    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight")
    pyplot().close(fig)
    text = buf.getvalue()
    return text[text.index("<svg") :]
