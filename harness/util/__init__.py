"""Plumbing with no knowledge of cloth or methods: atomic writes, locks, canonical JSON and
its digest, cache reads that heal, safe unpickling, progress bars and opt-in profiles of
child processes.

Kept apart so that the protocol (harness/protocol/) and the reports (harness/report/)
share one spelling of each of these, and so they can be read without the simulator.
"""
