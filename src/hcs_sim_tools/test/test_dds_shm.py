import os

from hcs_sim_tools import dds_shm


def test_stale_files_go_and_open_ones_stay():
    stale = '/dev/shm/fastrtps_hcs_test_stale'
    held = '/dev/shm/fastrtps_hcs_test_held'
    open(stale, 'w').close()
    with open(held, 'w'):
        dds_shm.clean()
        assert not os.path.exists(stale)
        assert os.path.exists(held)
    os.unlink(held)
