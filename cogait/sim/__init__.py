"""Offline studies: reproductions of the seeds' experiments, cohorts of virtual patients."""
