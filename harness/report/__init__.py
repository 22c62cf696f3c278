"""What the harness shows of finished runs: results tables, charts, episode pictures, and
the page that holds them all (`harness report`).

Everything here reads summaries, records or one rollout and draws them; nothing here
changes a result (the commands are in the README, "Commands").
"""
