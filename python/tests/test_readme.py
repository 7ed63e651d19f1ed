"""The README's Python examples run as written."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def test_readme_python_blocks_run(gpu, tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README has Python examples"
    monkeypatch.chdir(tmp_path)  # the examples write files
    for code in blocks:
        exec(compile(code, str(README), "exec"), {})
    assert (tmp_path / "teapot.png").read_bytes()[:4] == b"\x89PNG"
