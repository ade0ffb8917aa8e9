"""The paper's reproductions: one module per key of runner.FIGURES, each exposing
`run(out_dir) -> FigureResult`; runner writes reproduction/ (summary.json, REPORT.md, figures).
"""
