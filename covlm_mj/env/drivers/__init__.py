"""Scripted drivers that use only the observation (pure pursuit) and the episode loop that runs any policy."""
