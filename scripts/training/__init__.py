"""What ``scripts/train.py`` adds to rl-zoo3: a manifest beside the model, lineage, a final check.

* :mod:`.zoo`: run rl-zoo3's training in this process and find the run it wrote;
* :mod:`.lineage`: the ``--init-from`` parent, checked against its manifest's SHA-256;
* :mod:`.manifest`: the model and its manifest written as one verified pair;
* :mod:`.evaluation`: the trained model against random actions on the same seeds.
"""
