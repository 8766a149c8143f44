# @package segmenter
# The category-conditioned segmenter (the detector stand-in of the segmentation ablation): trained with
# objdis train-seg train_seg.condition=category 'train_seg.out=${out_dir}/train-seg/${profile_name}-category'.
checkpoint: ${out_dir}/train-seg/${profile_name}-category/model.pt
