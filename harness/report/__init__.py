"""What the harness shows of finished runs: results tables, charts and episode pictures.

Everything here reads summaries, records or one rollout and draws them; nothing here
changes a result (the commands are in the README, "Commands").
"""
