"""Reports: the thesis's tables and figures from the workflow's results."""
