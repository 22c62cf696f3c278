"""CLIPort (Shridhar et al., CoRL 2021) as method `cliport`: language-conditioned pick
attention and place transport from a CLIP semantic stream and an RGB-D spatial stream.

    config     CLIPortConfig and the tiny / small / paper presets (plain data, no torch)
    method     the light Method plugin the entry point names (no torch at import)
    inputs     the image-to-input function training and acting share (RGB, height map)
    text       the sentence embedding: CLIP's (text projection) or the offline MiniLM's
    streams    the spatial ResNet, the semantic CLIP decoder, lateral fusion
    transport  rotated query crops and their cross-correlation with the key features
    model      our architecture (`small`, `tiny`): the CLIP vision tower and the
               attention, key and query networks
    paper_model  the official architecture (`paper`): the official agent's computation
    lingunet   the official networks under their names (ResNet45_10s, CLIPLingUNetLat)
    clip_rn50  CLIP RN50 under OpenAI's names, and reading its weights
    official   how an official checkpoint's names map to ours
    data       DemoTorchDataset samples with the network's inputs
    policy     acting: pick argmax on the cloth mask, then the transport around it
    training   the one-hot cross-entropies, the shared trainer and checkpoints
"""
