"""QA figures: functions that take results (Datasets) and return matplotlib Figures."""
