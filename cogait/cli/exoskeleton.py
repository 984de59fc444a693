"""``cogait exoskeleton <verb>``: the ZMP-based adaptive exoskeleton (Gomes, Silveira, Siqueira; seed 001), offline.

    cogait exoskeleton pattern --Ds 0.5 --Tc 0.9 --json p.json    the walking pattern whose ZMP stays nearest
                                                                  the support polygon's centre (eqs. 1-7)
    cogait exoskeleton synthesize --json hinf.json                 the H-infinity tracking feedback from
                                                                  quasi-LPV LMIs (eqs. 13-18)
    cogait exoskeleton adapt --patient "Ds=0.54,Tc=0.86" --json a.json  the step adaptation toward a virtual
                                                                  patient (eqs. 19-22)
    cogait exoskeleton simulate --steps 6 --json sim.json         the closed-loop walk (sections III-VI)
    cogait exoskeleton animate --out walk.gif                     its stick figure (cf. Fig. 7)

Each verb lives in a module of its own (``exoskeleton_<verb>``; the walk's two in ``exoskeleton_simulate``),
which registers its parser here.
"""

from __future__ import annotations

from cogait.cli import exoskeleton_adapt, exoskeleton_pattern, exoskeleton_simulate, exoskeleton_synthesize


def register(subparsers) -> None:
    device = subparsers.add_parser("exoskeleton",
                                   help="ZMP exoskeleton (Gomes et al.): walking patterns, H-infinity synthesis, "
                                        "step adaptation, the closed-loop walk",
                                   description=__doc__.split("\n\n")[0])
    verbs = device.add_subparsers(dest="verb", metavar="VERB", required=True)
    exoskeleton_pattern.register(verbs)
    exoskeleton_synthesize.register(verbs)
    exoskeleton_adapt.register(verbs)
    exoskeleton_simulate.register(verbs)
