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


def _report_with_everything(tmp_path, name="r"):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = Report("Title <&>")
    r.heading("Heading <h>")
    r.text("Text with <script>alert(1)</script>, `a<b` and **bold**.\n\n- one\n- two")
    r.table(Table("t", "Caption <t>", [("a", "A <col>"), ("b", "B")],
                  [{"a": "<td>x", "b": 1.0}, {"a": "y", "b": None, "bad": 1}],
                  note="note <n>", flag="bad"))
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    r.figure(Figure("fig1", "Caption <f>", fig))
    out = tmp_path / name
    r.write(out)
    return out


def test_html_escapes_every_user_string_and_renders_markdown(tmp_path):
    page = (_report_with_everything(tmp_path) / "report.html").read_text()
    assert "<script>" not in page and "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert "<td>&lt;td&gt;x</td>" in page and "<th>A &lt;col&gt;</th>" in page
    assert "<title>Title &lt;&amp;&gt;</title>" in page and "<h2>Heading &lt;h&gt;</h2>" in page
    assert "<code>a&lt;b</code>" in page and "<strong>bold</strong>" in page
    assert "<li>one</li>" in page and '<p class="note">note &lt;n&gt;</p>' in page
    # the second row is flagged, the first not; None shows as "-"
    assert '<tr><td>&lt;td&gt;x</td><td>1</td></tr><tr class="flag"><td>y</td><td>-</td></tr>' \
        in page


def test_html_is_self_contained_with_the_figure_embedded(tmp_path):
    import base64

    out = _report_with_everything(tmp_path)
    page = (out / "report.html").read_text()
    png = (out / "figures" / "fig1.png").read_bytes()
    assert f'src="data:image/png;base64,{base64.b64encode(png).decode()}"' in page
    assert "<figcaption>Caption &lt;f&gt;</figcaption>" in page
    assert 'alt="Caption &lt;f&gt;"' in page
    # nothing to fetch: no link, script or external image
    assert "http" not in page and "<link" not in page and "<script" not in page
    md = (out / "report.md").read_text()
    assert "![Caption <f>](figures/fig1.png)" in md  # report.md unchanged: plain Markdown


def test_report_bytes_are_deterministic(tmp_path):
    a = _report_with_everything(tmp_path, "a")
    b = _report_with_everything(tmp_path, "b")
    for f in ("report.html", "report.md", "tables/t.csv", "figures/fig1.png"):
        assert (a / f).read_bytes() == (b / f).read_bytes(), f


def test_table_to_html_fragment():
    t = Table("t", "T", [("k", "K")], [{"k": "a|b"}])
    assert t.to_html() == ("<h3>T</h3><table><thead><tr><th>K</th></tr></thead><tbody>"
                           "<tr><td>a|b</td></tr></tbody></table>")
