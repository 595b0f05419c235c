"""Reporting: leaderboards (pandas) and plots (matplotlib) from run folders."""
