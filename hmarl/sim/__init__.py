"""The simulation layer: the multimodal user simulation of the paper's section 3 for any dialogue domain
(`config`, the simulator file; `users`, its simulator; `draws`), the Quiz's extension of it (`quiz`), the
simulator a file asks for (`make`), the readings of what the paper leaves open about it (`readings`), and the
words of a dialogue (`render`)."""
