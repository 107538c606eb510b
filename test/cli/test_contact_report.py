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
