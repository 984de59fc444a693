"""Adaptation laws: the interface every law offers (:mod:`base`), generic optimisers (:mod:`optim`), and the seed's
three laws of Jezernik 2004 (:mod:`jezernik2004`)."""

from cogait.adaptation.base import AdaptationLaw, StrideData

__all__ = ["AdaptationLaw", "StrideData"]
