"""Scenarios: collaborative turn-taking cooking and competitive hide-and-seek."""
