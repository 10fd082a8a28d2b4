"""Learning: demonstrations, exploration datasets and the misalignment models.

Submodules are imported explicitly (``from insertkit.learning.demonstration import
Demonstration``) so that importing one does not load the others.
"""
