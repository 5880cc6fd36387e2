"""The alignment targets — word onset median ≤ 20 ms, p90 ≤ 60 ms, viseme frames ≥ 85 % — on the small eSpeak CI
set, and on the other synthesizers (Festival dev and held-out voices, Flite) where they are installed."""

import pytest

from expressive_speech.core import RuleBook

from .eval_align import CI, CI_TEXTS, FESTIVAL_SETS, FLITE_SETS, TEXTS, festival_available, flite_available, \
    format_report, run


def _meets_the_targets(report):
    print(format_report(report))
    for name, r in report.items():
        assert r["onset_median_ms"] <= 20, (name, r)
        assert r["onset_p90_ms"] <= 60, (name, r)
        assert r["viseme_agreement"] >= 0.85, (name, r)


def test_ci_set_meets_the_targets():
    _meets_the_targets(run(CI, CI_TEXTS, RuleBook.load()))


@pytest.mark.parametrize("name", ["festival-dev", "festival-test", "flite-test"])
def test_another_synthesizer_meets_the_targets(name):
    available = flite_available() if name.startswith("flite") else festival_available()
    if not available:
        pytest.skip(f"{name.split('-')[0]} is not installed (make sysdeps installs it)")
    sets = FLITE_SETS if name.startswith("flite") else FESTIVAL_SETS
    _meets_the_targets(run({name: sets[name]}, TEXTS, RuleBook.load()))
