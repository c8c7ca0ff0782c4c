"""Cross-validation harness, reports and the command-line interface.

The only package that combines the others, plots, prints tables or writes files.
"""
