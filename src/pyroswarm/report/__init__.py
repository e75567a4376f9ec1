"""Report: tables, plots, animations and HTML pages made from runs."""
