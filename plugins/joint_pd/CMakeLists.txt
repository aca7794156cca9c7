torquelab_plugin(joint_pd joint_pd.cpp)
