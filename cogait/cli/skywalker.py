"""``cogait skywalker <verb>``: the MIT-Skywalker (Artemiadis & Krebs), offline.

    cogait skywalker cam --json cam.json          design the cam of Table 1 (or another: --stroke-m, ...)
    cogait skywalker simulate --json sim.json     an offline trial of the passive leg under the seed's controller
    cogait skywalker track VIDEO --json t.json    track the heel marker in a video (or a camera index)

Each verb lives in a module of its own (``skywalker_<verb>``), which registers its parser here.
"""

from __future__ import annotations

from cogait.cli import skywalker_cam, skywalker_simulate, skywalker_track


def register(subparsers) -> None:
    device = subparsers.add_parser("skywalker", help="MIT-Skywalker (Artemiadis & Krebs): cam, planner, tracking",
                                   description=__doc__.split("\n\n")[0])
    verbs = device.add_subparsers(dest="verb", metavar="VERB", required=True)
    skywalker_cam.register(verbs)
    skywalker_simulate.register(verbs)
    skywalker_track.register(verbs)
