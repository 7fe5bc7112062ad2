"""What the analysis report and the sweep report share: a report as blocks rendered to a
self-contained HTML page or Markdown (document.py), a rendered figure's files (figure_file.py)
and one look for every figure (figure_style.py: fonts, colors, margins, saving PNG and SVG).

May import: the ground floor (records/: the feature names, for the features' colors). It sits
below analysis/ and sweep/, which both import it; it imports neither.
"""
