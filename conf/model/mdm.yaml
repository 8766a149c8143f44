# Mask-Driven Model: depth + RGB + mask + query (objdis.policy.models.ModelSpec)
name: mdm
mask: null              # the mask channel (null: the model's own; see objdis.policy.models)
vector: default         # location | pose | gps | null (default: the model's own)
image_size: 224         # px of the policy's image input (the render is area-downsampled, the mask max-pooled)
hidden: 512             # GRU state (the original's 512)
core: gru               # gru (the original's code) | lstm (the paper's text) | none (memoryless)
embed: 512              # the CNN's and the vector MLP's output
