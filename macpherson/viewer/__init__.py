"""Viewer: Meshcat scene of a suspension, sweep animation, static HTML export and live server.
"""
