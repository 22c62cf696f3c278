"""Compatibility layers for code and data written against other cloth simulators.

Each simulator gets its own subpackage (`harness.compat.softgym`); nothing outside this
package imports it, so the rest of the harness keeps its own conventions
(docs/architecture.md, "Layers").
"""
