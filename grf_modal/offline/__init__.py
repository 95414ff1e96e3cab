"""The offline application: streaming analysis of a recording, batch studies, rows, reports."""
