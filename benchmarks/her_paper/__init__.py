"""The HER paper's experiments (section 4): `python -m benchmarks.her_paper.NAME`."""
