"""The Rerun sink: trials logged column-wise, the View registry, the viewer and the notebook."""
