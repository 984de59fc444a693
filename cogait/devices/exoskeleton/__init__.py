"""The ZMP-based adaptive lower-limb exoskeleton of seed 001 (Gomes, Silveira, Siqueira), offline: the orthosis and
patient as a planar seven-link biped (:mod:`.body`). The pattern generator, the H-infinity controller and the step
adaptation come next (issue 20).

Frames: x forward, z up, the sagittal plane; angles counter-clockwise (cogait.models.planar_chain's convention).
"""
