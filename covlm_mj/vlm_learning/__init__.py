"""A learned CO-CoT VLM: oracle-labelled datasets, a tiny InternVL trained on them, its evaluation.

`dataset` drives episodes and records each guidance moment (six class views, context, the oracle's
three-turn dialogue and its labels); `tokenizer` and `model` build a small InternVL-architecture
checkpoint (or load a real one); `train` teacher-forces the three assistant turns; `evaluate` scores any
backend against the oracle labels. The trained folder loads unchanged with `--backend hf --model DIR`.
"""
