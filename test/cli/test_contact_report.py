"""docs/contact.md's tables regenerate from the committed contact-run summaries (issue 19)."""
from pathlib import Path

from mdslip_core.cli.contact_report import deadbeat_markdown, open_loop_markdown

ROOT = Path(__file__).parents[2]


def test_contact_doc_tables_are_the_committed_runs():
    folder = ROOT / "docs" / "contact" / "quick"
    doc = (ROOT / "docs" / "contact.md").read_text()
    ol, db = open_loop_markdown(folder), deadbeat_markdown(folder)
    assert ol in doc and db in doc
    assert "| MD-SLIP | T1 | 2.74 | 0 | 60 | 50 | 40 |" in ol  # Table 4 row, paper first


def test_contact_doc_tables_are_the_committed_paper_size_runs():
    """The paper-size runs (100 x 100 ICs, 1000 + 1000 strides): their tables, with two
    decimals, are in the doc; MD-SLIP fails on every rough terrain at every mu."""
    folder = ROOT / "docs" / "contact" / "full"
    doc = (ROOT / "docs" / "contact.md").read_text()
    ol, db = open_loop_markdown(folder), deadbeat_markdown(folder)
    assert ol in doc and db in doc
    assert "| MD-SLIP | T1 | 2.74 |" in ol and "| 48.58 |" in ol
    rough = [line for line in ol.splitlines()
             if line.startswith("| MD-SLIP | T") and " T1 " not in line][:6]
    assert rough and all(line.count("100.00") >= 3 for line in rough)
