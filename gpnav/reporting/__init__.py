"""Figures, tables and the HTML/Markdown report."""
