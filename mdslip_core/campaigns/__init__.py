"""Sect. 5 campaigns: the chunked, resumable runner and the paper's tasks and tables."""
