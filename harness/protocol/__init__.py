"""The benchmark protocol (docs/protocol.md): what an episode is, how a step's observation
and action are made and checked, how an episode is scored, and how its record is kept.

The episode loop, the oracle references and the records live together here because every
number the harness reports passes through them; evaluation (harness/evaluation.py) and
the demonstrations (harness/demos.py) call them, and nothing here reads the command line.
"""
