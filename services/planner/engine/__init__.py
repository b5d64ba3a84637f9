"""The planner's domain core, with no HTTP, in one sub-package per idea, each importing only
those below it:

    text/      the tokenizer, scene deltas and the three heads' token sequences
    data/      D_sys2 transitions; name dropout and aliasing (names never seen in training)
    grammar/   the subgoal grammar learned from training edges, and child effects
    model/     the tiny transformer, the pretrained LM with LoRA, the backbone registry, drafter
    search/    Algorithm 1: decoding, batched tree search with the learned value, plan selection
    training/  the objective (Eq. 3.5's expectile loss), config, resumable state, evaluation
    checkpoint.py  a trained planner on disk, loaded (model, tokenizer, grammar, manifest)
    variants.py    chain, tree and full

Entry points:
    training.training.train_planner(sys2_jsonl, out_dir, TrainingConfig(variant=...))
    checkpoint.load_checkpoint(out_dir) -> LoadedPlanner
    LoadedPlanner.search_model() -> search.decoding.LearnedSearchModel
    search.tree_search.search(search_model, grammar, instruction, scene, variant=..., params=...)
        -> search.search_tree.SearchResult (plan, edges, complete, tree; .to_json())
"""
