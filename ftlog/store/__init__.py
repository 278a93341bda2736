"""Datasets on disk and on object storage: trial files, commits, recovery, the one atomic writer."""
