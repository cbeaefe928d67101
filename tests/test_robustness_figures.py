"""The figure functions scripts/soak prints (tests/robustness.py), at short
sizes: each runs for real and reports zero crashes, tracebacks and accepted
bad commands."""
from __future__ import annotations

from .robustness import BROKEN, KINDS, bad_file_figures, fuzz_figures, signing_figures


def test_fuzz_figures():
    f = fuzz_figures(seed=2, n=400)
    assert f["inputs"] == 400 and sum(f["kinds"].values()) == 400 and set(f["kinds"]) <= set(KINDS)
    assert f["alive"] and f["crashes"] == 0, f
    assert all(0.7 <= r <= 1.3 for r in f["heartbeat_rate"].values()), f


def test_signing_figures():
    f = signing_figures(n=3)
    assert f["signed_sent"] == f["signed_accepted"] == 3, f
    for kind in ("unsigned", "wrong_key", "replayed", "old_timestamp"):
        assert f[f"{kind}_sent"] == 3 and f[f"{kind}_accepted"] == 0, f
    assert f["crashes"] == 0 and not f["key_in_output"], f


def test_bad_file_figures():
    files = sorted(BROKEN.glob("*.xml"))[::9]
    f = bad_file_figures(files)
    assert f == {"files": len(files), "tracebacks": 0, "wrong_exit": 0, "unlocated": 0}
