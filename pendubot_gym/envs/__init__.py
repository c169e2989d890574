"""The Gymnasium envs over the kernel: settings, task, realism, randomisation, the single and the
batched env, the SB3 adapter, rendering."""
