# @package segmenter
# The paper's detector, torchvision's Mask R-CNN (an optional extra: pip install 'objdis[maskrcnn]' where a
# torchvision matching your torch exists). The file: a torchvision maskrcnn_resnet50_fpn state dict with
# 1 + 12 classes (objdis.sim.objects.CATEGORIES in order), trained elsewhere, wrapped by
# `python -c "from objdis.perception.maskrcnn import pack; pack('<state_dict>.pt', 'data/maskrcnn.pt')"`.
# Without torchvision the commands say so in one line; the built-in stand-in is segmenter_model=category.
checkpoint: ${paths.data}/maskrcnn.pt
