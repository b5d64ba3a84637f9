"""CLARA's evaluation on a labelled file in the SaGC schema (section 3.9.1, Table 3.4):
uncertainty quantification (AUROC clear vs uncertain) and three-way classification, for
CLARA and the baselines. Run it with `python -m pipelines.clara_eval`."""
