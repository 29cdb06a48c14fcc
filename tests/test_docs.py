"""Generated documentation is up to date with the variable tables and the parameter files."""

from uvms_fmu.app.docgen import stale


def test_generated_docs_are_current():
    assert stale() == [], "run `uvms docs` and commit the result"
