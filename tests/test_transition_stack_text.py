"""The description of a switch: a direct (HWBC) switch names each request applied at a step the way the smooth
(CWBC) stack names the same request while it runs; a partner appears only for a swap."""

import numpy as np

from uvms_wbc.solvers import DirectStack, Level, TransitionStack


def _levels() -> dict[str, Level]:
    return {nm: Level.equality([[1.0, float(k)]], [float(k)], nm) for k, nm in enumerate("ABCD")}


def _running_text(request) -> str:
    smooth = TransitionStack(["A", "B", "C"], n=2)
    request(smooth)
    smooth.step(0.0, _levels())
    return smooth.transition


def test_direct_switches_are_described_like_the_running_transitions():
    requests = [lambda s: s.add("D", index=1, duration=1.0), lambda s: s.remove("B", duration=1.0),
                lambda s: s.swap("A", "C", duration=1.0)]
    texts = [_running_text(r) for r in requests]
    assert texts[0] == "add D" and texts[1] == "remove B"       # no partner: nothing after the name
    assert texts[2].endswith("A / B")                           # the first adjacent step of the swap
    for request, text in zip(requests[:2], texts[:2], strict=True):
        direct = DirectStack(["A", "B", "C"], n=2)
        request(direct)
        d = direct.step(0.0, _levels()).diagnostics
        assert d.phase == "direct" and d.transition == text
    direct = DirectStack(["A", "B", "C"], n=2)
    for r in requests:
        r(direct)
    d = direct.step(0.0, _levels()).diagnostics
    assert d.transition == "add D; remove B; swap A / C"
    assert direct.active_names == ("C", "D", "A")
    np.testing.assert_array_equal(direct.final_names, direct.active_names)
