"""The planner's domain core, with no HTTP: tokenizer, backbone, value loss, training and
Algorithm 1 (batched tree search with a learned V). A FastAPI app wraps these modules.

Entry points:
    training.train_planner(sys2_jsonl_path, out_dir, TrainingConfig(variant=...)) -> TrainingResult
    checkpoint.load_checkpoint(out_dir) -> LoadedPlanner (model, tokenizer, grammar, manifest)
    LoadedPlanner.search_model() -> decoding.LearnedSearchModel (a search_model.SearchModel)
    tree_search.search(search_model, grammar, instruction, scene, variant=..., params=...)
        -> search_tree.SearchResult (plan, edges, complete, tree; .to_json())
"""
