"""The simulation layer: the multimodal user simulation of the paper's section 3 (`config`, `quiz`, `draws`), the
readings of what the paper leaves open about it (`readings`), and the words of a dialogue (`render`)."""
