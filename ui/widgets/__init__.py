"""Reusable Qt widgets (views only): scrolling plots, attitude indicator, position view, fit plots."""
