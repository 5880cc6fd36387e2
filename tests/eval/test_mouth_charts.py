"""2D mouth charts on real human speech (TIMIT sample, ../shared/human-dev), in each chart's own space.

Floors are what the presets reach, with a little margin (figures of the old linear map in the comments;
issue 11: aim for >= 70 % in Rhubarb's space, keep the closures)."""

import pytest

from .mouth_charts import DATA, format_report, run

# (tune floor, check floor)
RHUBARB_STRICT = (0.74, 0.73)      # one documented shape per phone; before: 63.0 / 64.0 %, always B 56.8 / 58.1 %
RHUBARB_SETS = (0.81, 0.80)        # Rhubarb's shape sets; before: 73.5 / 74.0 %, always B 60.6 / 61.6 %
RHUBARB_CLOSURES = (0.92, 0.84)    # bilabial frames shown as A; before: 88.6 / 76.0 %
BLAIR = (0.72, 0.72)               # Papagayo's mouths; before: 61.6 / 62.8 %, always etc 39.5 / 39.5 %
BLAIR_CLOSURES = (0.91, 0.84)      # as MBP; before: 89.4 / 76.0 %


@pytest.fixture(scope="module")
def report():
    if not (DATA / "MANIFEST.tsv").exists():
        pytest.skip(f"the human-speech set is not at {DATA} (its licence keeps it out of the repository)")
    rep = run("all")
    print(format_report(rep))
    return rep


@pytest.mark.parametrize("k, group", [(0, "tune"), (1, "check")])
def test_rhubarb_says_what_rhubarb_documents(report, k, group):
    r = report[f"rhubarb/{group}"]
    assert r["strict"] >= RHUBARB_STRICT[k], r
    assert r["agreement"] >= RHUBARB_SETS[k], r
    assert r["closures"] >= RHUBARB_CLOSURES[k], r
    assert r["strict"] > r["strict_baseline"] + 0.15, r  # far from "always B while speaking"


@pytest.mark.parametrize("k, group", [(0, "tune"), (1, "check")])
def test_preston_blair_says_what_papagayo_documents(report, k, group):
    r = report[f"preston_blair/{group}"]
    assert r["agreement"] >= BLAIR[k], r
    assert r["closures"] >= BLAIR_CLOSURES[k], r
    assert r["agreement"] > r["baseline"] + 0.3, r
