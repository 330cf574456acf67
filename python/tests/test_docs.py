"""Every ```python block of docs/python.md runs, in order, in one namespace (as a reader would
paste them into one session), from a scratch directory. The blocks assert what they show."""

import os
import re
from pathlib import Path

import pytest

DOC = Path(os.environ.get("LOCALSIGMA_SOURCE_DIR", Path(__file__).resolve().parents[2])) / "docs" / "python.md"


def blocks():
    text = DOC.read_text(encoding="utf-8")
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_the_document_has_examples():
    assert len(blocks()) >= 6


def test_every_example_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "docs_python_md"}
    for n, code in enumerate(blocks()):
        try:
            exec(compile(code, f"{DOC}:block{n + 1}", "exec"), namespace)
        except Exception as e:  # name the block that failed
            pytest.fail(f"docs/python.md block {n + 1} failed: {type(e).__name__}: {e}\n{code}")
