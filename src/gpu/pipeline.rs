//! A compute pipeline whose bindings are storage buffers or uniform texel
//! buffers (declared by a [`Table`]), with its descriptor set and
//! push-constant range.

use std::io::Cursor;
use std::sync::Arc;

use ash::vk;

use super::bindings::{Binding, Kind, Table};
use super::context::Context;
use crate::error::{Error, Result};

pub struct ComputePipeline {
    ctx: Arc<Context>,
    set_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    pipeline: vk::Pipeline,
    pool: vk::DescriptorPool,
    pub(crate) set: vk::DescriptorSet,
    bindings: &'static [(&'static str, Kind)],
}

impl ComputePipeline {
    /// Builds the pipeline for `spirv` with the bindings of table `T` in
    /// set 0, `push_bytes` of push constants, and each `(id, value)` of
    /// `constants` as the specialization constant of that `constant_id`.
    pub fn new<T: Table>(
        ctx: &Arc<Context>,
        spirv: &[u8],
        push_bytes: u32,
        constants: &[(u32, u32)],
    ) -> Result<ComputePipeline> {
        ComputePipeline::with_subgroup::<T>(ctx, spirv, push_bytes, constants, None)
    }

    /// [`ComputePipeline::new`], its subgroups `subgroup` invocations wide
    /// where given (`VK_EXT_subgroup_size_control`, which the context
    /// enabled where it says so).
    pub fn with_subgroup<T: Table>(
        ctx: &Arc<Context>,
        spirv: &[u8],
        push_bytes: u32,
        constants: &[(u32, u32)],
        subgroup: Option<u32>,
    ) -> Result<ComputePipeline> {
        let bindings = T::DECLARED;
        let code = ash::util::read_spv(&mut Cursor::new(spirv))
            .map_err(|e| Error::Internal(format!("the embedded SPIR-V is malformed: {e}")))?;
        let device = &ctx.device;
        let mut p = ComputePipeline {
            ctx: ctx.clone(),
            set_layout: vk::DescriptorSetLayout::null(),
            layout: vk::PipelineLayout::null(),
            pipeline: vk::Pipeline::null(),
            pool: vk::DescriptorPool::null(),
            set: vk::DescriptorSet::null(),
            bindings,
        };

        let binding_infos: Vec<_> = bindings
            .iter()
            .enumerate()
            .map(|(b, &(_, kind))| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b as u32)
                    .descriptor_type(kind.descriptor_type())
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&binding_infos);
        // SAFETY: creates on a live device; each handle is stored in `p` at
        // once, so its Drop destroys whatever was made if a later step fails.
        unsafe {
            p.set_layout = device
                .create_descriptor_set_layout(&info, None)
                .map_err(Error::vk("vkCreateDescriptorSetLayout"))?;
            ctx.created(1);

            let set_layouts = [p.set_layout];
            let ranges = [vk::PushConstantRange::default()
                .stage_flags(vk::ShaderStageFlags::COMPUTE)
                .offset(0)
                .size(push_bytes)];
            let info = vk::PipelineLayoutCreateInfo::default()
                .set_layouts(&set_layouts)
                .push_constant_ranges(&ranges);
            p.layout = device
                .create_pipeline_layout(&info, None)
                .map_err(Error::vk("vkCreatePipelineLayout"))?;
            ctx.created(1);

            let info = vk::ShaderModuleCreateInfo::default().code(&code);
            let module = device
                .create_shader_module(&info, None)
                .map_err(Error::vk("vkCreateShaderModule"))?;
            let entries: Vec<vk::SpecializationMapEntry> = constants
                .iter()
                .enumerate()
                .map(|(i, &(id, _))| {
                    vk::SpecializationMapEntry::default()
                        .constant_id(id)
                        .offset(4 * i as u32)
                        .size(4)
                })
                .collect();
            let values: Vec<u32> = constants.iter().map(|&(_, v)| v).collect();
            let data: &[u8] = bytemuck::cast_slice(&values);
            let specialization = vk::SpecializationInfo::default()
                .map_entries(&entries)
                .data(data);
            let mut required = vk::PipelineShaderStageRequiredSubgroupSizeCreateInfoEXT::default()
                .required_subgroup_size(subgroup.unwrap_or(0));
            let mut stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::COMPUTE)
                .module(module)
                .name(c"main")
                .specialization_info(&specialization);
            if subgroup.is_some() && ctx.info.subgroup_size_control {
                stage = stage.push_next(&mut required);
            }
            let info = [vk::ComputePipelineCreateInfo::default()
                .stage(stage)
                .layout(p.layout)];
            let created = device.create_compute_pipelines(vk::PipelineCache::null(), &info, None);
            // The module is only needed while the pipeline is created.
            device.destroy_shader_module(module, None);
            p.pipeline = created.map_err(|(_, e)| Error::vk("vkCreateComputePipelines")(e))?[0];
            ctx.created(1);

            let sizes: Vec<vk::DescriptorPoolSize> = [
                vk::DescriptorType::STORAGE_BUFFER,
                vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
            ]
            .into_iter()
            .map(|ty| {
                let n = bindings.iter().filter(|(_, k)| k.descriptor_type() == ty);
                (ty, n.count() as u32)
            })
            .filter(|&(_, n)| n > 0)
            .map(|(ty, n)| vk::DescriptorPoolSize::default().ty(ty).descriptor_count(n))
            .collect();
            let info = vk::DescriptorPoolCreateInfo::default()
                .max_sets(1)
                .pool_sizes(&sizes);
            p.pool = device
                .create_descriptor_pool(&info, None)
                .map_err(Error::vk("vkCreateDescriptorPool"))?;
            ctx.created(1);

            let info = vk::DescriptorSetAllocateInfo::default()
                .descriptor_pool(p.pool)
                .set_layouts(&set_layouts);
            p.set = device
                .allocate_descriptor_sets(&info)
                .map_err(Error::vk("vkAllocateDescriptorSets"))?[0];
        }
        Ok(p)
    }

    /// Points the bindings at `table`'s targets, which must be of the
    /// table this pipeline was made with. The set must not be in use by a
    /// pending submission.
    pub fn bind<T: Table>(&self, table: &T) -> Result<()> {
        let targets = table.targets();
        if T::DECLARED != self.bindings
            || targets
                .iter()
                .zip(self.bindings)
                .any(|(t, (_, k))| t.kind() != *k)
        {
            return Err(Error::Internal(
                "bound with another pipeline's binding table".into(),
            ));
        }
        let buffer_infos: Vec<[vk::DescriptorBufferInfo; 1]> = targets
            .iter()
            .map(|t| match *t {
                Binding::Storage(b, size) => [vk::DescriptorBufferInfo::default()
                    .buffer(b)
                    .offset(0)
                    .range(size)],
                Binding::Texels(_) => [vk::DescriptorBufferInfo::default()],
            })
            .collect();
        let views: Vec<[vk::BufferView; 1]> = targets
            .iter()
            .map(|t| match *t {
                Binding::Texels(v) => [v],
                Binding::Storage(..) => [vk::BufferView::null()],
            })
            .collect();
        let writes: Vec<_> = targets
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let w = vk::WriteDescriptorSet::default()
                    .dst_set(self.set)
                    .dst_binding(i as u32)
                    .descriptor_type(t.kind().descriptor_type());
                match t {
                    Binding::Storage(..) => w.buffer_info(&buffer_infos[i]),
                    Binding::Texels(_) => w.texel_buffer_view(&views[i]),
                }
            })
            .collect();
        // SAFETY: the set, buffers and views are live, and the caller
        // guarantees the set is not in use.
        unsafe { self.ctx.device.update_descriptor_sets(&writes, &[]) };
        Ok(())
    }

    /// Records bind, push constants and dispatch.
    pub fn record_dispatch(&self, cmd: vk::CommandBuffer, push: &[u8], groups: [u32; 3]) {
        let d = &self.ctx.device;
        // SAFETY: `cmd` is recording; the set was bound to live buffers.
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.pipeline);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                self.layout,
                0,
                &[self.set],
                &[],
            );
            d.cmd_push_constants(cmd, self.layout, vk::ShaderStageFlags::COMPUTE, 0, push);
            d.cmd_dispatch(cmd, groups[0], groups[1], groups[2]);
        }
    }
}

impl Drop for ComputePipeline {
    fn drop(&mut self) {
        if self.ctx.is_stalled() {
            return; // a submission still running may use it: left alive
        }
        let d = &self.ctx.device;
        // SAFETY: no submission using the pipeline is pending (every
        // submission is waited for); reverse order of creation. Destroying
        // a null handle is a no-op.
        unsafe {
            let live = [
                self.pool != vk::DescriptorPool::null(),
                self.pipeline != vk::Pipeline::null(),
                self.layout != vk::PipelineLayout::null(),
                self.set_layout != vk::DescriptorSetLayout::null(),
            ];
            d.destroy_descriptor_pool(self.pool, None);
            d.destroy_pipeline(self.pipeline, None);
            d.destroy_pipeline_layout(self.layout, None);
            d.destroy_descriptor_set_layout(self.set_layout, None);
            self.ctx
                .destroyed(live.iter().filter(|&&l| l).count() as i64);
        }
    }
}
