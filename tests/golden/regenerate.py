"""Write the golden plan documents that ``tests/test_golden.py`` compares against.

Run only when a change of behaviour is intended, and say in the commit what changed and
why: the golden files pin the plan JSON of every built-in object and of one point cloud.

    .venv/bin/python tests/golden/regenerate.py
"""

from __future__ import annotations

import gzip
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

from tests.test_golden import GOLDEN_DIR, golden_cases, golden_document  # noqa: E402


def main() -> None:
    for name in golden_cases():
        document = golden_document(name)
        path = os.path.join(GOLDEN_DIR, f"plan_{name}.json.gz")
        with gzip.open(path, "wt", encoding="utf-8") as fh:
            json.dump(document, fh, indent=1, sort_keys=True)
        print(f"wrote {path}: {len(document['candidates'])} candidates")


if __name__ == "__main__":
    main()
