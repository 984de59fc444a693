"""The real-time side: a fixed-rate loop on a monotonic clock and its timing statistics (issue 11, in progress)."""
