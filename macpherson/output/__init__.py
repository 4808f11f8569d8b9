"""Output: files written whole or not at all, tables, figures and the study report."""
