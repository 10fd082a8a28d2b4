"""Evaluation: camera error models, insertion protocols, figures and the paper's report."""
