"""The BibTeX entries every landlab_geoflow component cites (its ``_cite_as``)."""

CITATION = """
@article{tayyebi2022twophase,
  author = {Moussavi Tayyebi, Saeid and Pastor, Manuel and Hern{\\'a}ndez, Andrei and
            Gao, Lingang and Mart{\\'i}n Stickle, Miguel and Yifru, Ashenafi Lulseged and
            Thakur, Vikas},
  title = {Two-Phase Two-Layer Depth-Integrated {SPH-FD} Model: Application to Lahars
           and Debris Flows},
  journal = {Land},
  volume = {11},
  number = {10},
  pages = {1629},
  year = {2022},
  doi = {10.3390/land11101629}
}
@misc{landlab_geoflow,
  title = {landlab\\_geoflow: two-phase two-layer SPH-FD debris flows for Landlab},
  year = {2026}
}
"""
