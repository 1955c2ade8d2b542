"""The test helpers' own rule: concurrent tests never share a ROS domain."""
import rosutil


def test_each_xdist_worker_has_its_own_domain_ids_and_repeats_them_only_after_all(monkeypatch):
    monkeypatch.setenv('PYTEST_XDIST_WORKER_COUNT', '2')
    ids = {}
    for worker in ('gw0', 'gw1'):
        monkeypatch.setenv('PYTEST_XDIST_WORKER', worker)
        ids[worker] = [rosutil.new_domain_id() for _ in range(50)]
    assert all(1 <= i <= rosutil.DOMAIN_IDS for i in ids['gw0'] + ids['gw1'])
    assert {i % 2 for i in ids['gw0']} == {1} and {i % 2 for i in ids['gw1']} == {0}
    assert len(set(ids['gw0'])) == 50 and len(set(ids['gw1'])) == 50    # 50 ids each


def test_without_xdist_the_ids_of_one_run_repeat_only_after_all_100(monkeypatch):
    monkeypatch.delenv('PYTEST_XDIST_WORKER', raising=False)
    monkeypatch.delenv('PYTEST_XDIST_WORKER_COUNT', raising=False)
    ids = [rosutil.new_domain_id() for _ in range(rosutil.DOMAIN_IDS)]
    assert sorted(ids) == list(range(1, rosutil.DOMAIN_IDS + 1))
