"""Tests of the report page: rendering, self-containment and exact numbers."""

from __future__ import annotations

import base64
import re

import pytest

from feeddrive.report import (
    Image,
    Section,
    format_number,
    inspect_page,
    ratio,
    render_page,
    side_by_side,
    write_page,
)

PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNk+M9QDwADhgGAWjR9awAAAABJRU5ErkJggg=="
)


def page() -> str:
    table = side_by_side(
        "Table 1 <orders>",
        [2, 3],
        [
            ("equation error [cm^2/s^2]", [0.25, 3.4e-3], [0.2483, 0.3449e-2]),
            ("cond", [1e4, None], None),
        ],
    )
    section = Section(
        "Experiment & one",
        verdict="order 3 chosen",
        passed=True,
        paragraphs=["a < b"],
        tables=[table],
        images=[Image(PNG, 'figure "2"')],
    )
    return render_page("feeddrive report", [section, Section("empty", passed=False, verdict="x")])


def test_a_rendered_page_is_well_formed_and_self_contained() -> None:
    text = page()
    found = inspect_page(text)
    assert found.ok, found.problems
    assert found.images == 1 and found.tables == 1
    assert "Experiment &amp; one" in text and "a &lt; b" in text
    assert 'class="verdict pass"' in text and 'class="verdict fail"' in text
    src = re.search(r'<img src="data:image/png;base64,([^"]+)"', text)
    assert src is not None and base64.b64decode(src.group(1)) == PNG


def test_number_cells_carry_their_exact_values() -> None:
    found = inspect_page(page())
    assert found.values == [0.25, 3.4e-3, 0.2483, 0.3449e-2, 0.25 / 0.2483, 3.4e-3 / 0.3449e-2, 1e4]
    assert format_number(0.0034490000001) == "0.003449"
    assert format_number(12) == "12"
    assert format_number(float("nan")) == "nan"


def test_side_by_side_lays_out_ours_paper_ratio() -> None:
    t = side_by_side("t", [2, 3], [("x", [2.0, None], [1.0, 4.0]), ("y", [1.0, 1.0], None)])
    assert [r[1] for r in t.rows] == ["ours", "paper", "ours / paper", "ours"]
    assert t.rows[2][2:] == [2.0, None]
    assert t.columns == ["quantity", "", "2", "3"]
    assert ratio(1.0, 0.0) is None and ratio(None, 1.0) is None and ratio(3.0, 2.0) == 1.5


@pytest.mark.parametrize(
    ("bad", "problem"),
    [
        ('<img src="figure.png">', "not a data: URI"),
        ("<div><p>x</div>", "closes <p>"),
        ("<section>", "</body> closes <section>"),
        ('<link rel="stylesheet" href="s.css">', "outside file"),
        ('<a href="https://example.org">x</a>', "refers outside"),
    ],
)
def test_the_inspector_finds_what_a_browser_would_miss(bad: str, problem: str) -> None:
    text = page().replace("</body>", bad + "</body>")
    found = inspect_page(text)
    assert not found.ok and any(problem in p for p in found.problems)


def test_a_truncated_page_is_caught() -> None:
    found = inspect_page(page().replace("</body>\n</html>\n", ""))
    assert found.problems == ["<html> is never closed", "<body> is never closed"]


def test_write_page(tmp_path) -> None:
    path = write_page(tmp_path / "report.html", "t", [Section("s")], subtitle="sub")
    text = path.read_text(encoding="utf-8")
    assert inspect_page(text).ok and "sub &#183; generated" in text
