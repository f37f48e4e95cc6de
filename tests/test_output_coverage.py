"""Every output of every built FMU is read by name in some test: a new output
without a test that looks at it fails here. The FMU list and the outputs come from the FMUs."""

from __future__ import annotations

import re
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def test_every_output_is_read_by_name_in_a_test(all_infos):
    texts = {p.name: p.read_text() for p in TESTS.glob("test_*.py") if p.name != Path(__file__).name}
    missing = []
    for info in all_infos.values():
        for name in info.outputs:
            quoted = re.compile(r"""["']""" + re.escape(name) + r"""["']""")
            if not any(quoted.search(t) for t in texts.values()):
                missing.append(f"{info.name}.{name}")
    assert not missing, f"outputs no test reads by name: {missing}"
