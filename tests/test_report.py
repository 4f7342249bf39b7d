"""Report writer: Markdown, self-contained HTML, CSV tables, PNG figures."""

import csv
import math

from jacketctl.io.report import Figure, Report, Table, fmt


def test_fmt():
    assert fmt(None) == "-" and fmt(math.nan) == "-" and fmt(True) == "yes"
    assert fmt(0.123456789) == "0.12346" and fmt([1.0, 2.5]) == "1, 2.5" and fmt(3) == "3"


def test_report_round_trip(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = Report("Test report")
    r.heading("Section")
    r.text("Some `code` and **bold**.\n\n- a\n- b")
    t = Table("t1", "Table one", [("name", "Name"), ("v", "Value (m)")],
              [{"name": "x", "v": 1.5, "bad": True}, {"name": "y", "v": None}], note="n",
              flag="bad")
    r.table(t)
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    r.figure(Figure("f1", "A line", fig))
    r.write(tmp_path)
    md = (tmp_path / "report.md").read_text()
    assert "| ! x | 1.5 |" in md and "| y | - |" in md and "figures/f1.png" in md
    page = (tmp_path / "report.html").read_text()
    assert "data:image/png;base64," in page and "<code>code</code>" in page
    assert 'class="flag"' in page and "<li>a</li>" in page
    rows = list(csv.reader((tmp_path / "tables" / "t1.csv").open()))
    assert rows == [["name", "v"], ["x", "1.5"], ["y", ""]]
    png = (tmp_path / "figures" / "f1.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
