"""Benchmarks of the control step, the offline loop and the loop over DDS."""
