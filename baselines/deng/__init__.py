"""Deng et al. (ICRA 2024): a language-conditioned graph model, as method `deng`.

    config    DengConfig and the tiny / small / paper presets (plain data, no torch)
    method    the light Method plugin the entry point names (no torch at import)
    points    masked depth -> world points -> voxel grid -> farthest points (numpy), the
              pick-point label, and points back to pixels through the observation's camera
    graph     the radius graph on the sampled points: edges, [dx, dy, dz, |d|], centred xyz
    gnn       the edge GNN (encoder + message-passing blocks, torch_geometric's MetaLayer)
    text      the text tower: CLIP's text encoder, or the offline MiniLM
    fusion    the official code's ViT-style fusion blocks (fusion_block "vit")
    model     text + depth-patch + graph-node tokens -> fusion transformer -> pick / place
    official  the official code's state_dict names -> ours (DengMethod.load_official)
    data      DemoTorchDataset samples with the graph's points and the pick-point labels
    policy    acting: the most likely point, mapped back to a pixel; the place heatmap
    training  the loss, the shared trainer and checkpoints (baselines/common)
"""
